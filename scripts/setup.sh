#!/usr/bin/env bash
# Installs whatever scripts/packages.txt lists that is missing: Debian packages with apt-get,
# npm folders with `npm ci`. Idempotent, and a no-op taking well under a second when everything
# is present. Run as root or with sudo available.
set -euo pipefail
cd "$(dirname "$0")/.."

list=scripts/packages.txt
sudo_cmd=()
if [ "$(id -u)" -ne 0 ]; then sudo_cmd=(sudo); fi

field() { awk -v kind="$1" '$1 == kind { print $2 }' "$list"; }

mapfile -t apt_wanted < <(field build; field test; field run)

# --list: what this script installs (whether present or not), "apt NAME" / "npm DIR" per line.
if [ "${1:-}" = "--list" ]; then
  printf 'apt %s\n' "${apt_wanted[@]}"
  for cmd in $(field node); do echo "apt $([ "$cmd" = node ] && echo nodejs || echo "$cmd")"; done
  for dir in $(field npm; field npm-test); do echo "npm $dir"; done
  exit 0
fi
installed=$(dpkg-query -W -f='${Package} ${Status}\n' "${apt_wanted[@]}" 2>/dev/null \
  | awk '$NF == "installed" { print $1 }' || true)
missing=()
for pkg in "${apt_wanted[@]}"; do
  grep -qx "$pkg" <<<"$installed" || missing+=("$pkg")
done
# Commands such as node and npm may come from elsewhere; install Debian's only if absent.
for cmd in $(field node); do
  command -v "$cmd" >/dev/null 2>&1 || missing+=("$([ "$cmd" = node ] && echo nodejs || echo "$cmd")")
done

if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  "${sudo_cmd[@]}" apt-get update -q
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -q --no-install-recommends \
    "${missing[@]}"
fi

for dir in $(field npm; field npm-test); do
  [ -f "$dir/package-lock.json" ] || { echo "setup: $dir has no package-lock.json" >&2; exit 1; }
  stamp="$dir/node_modules/.package-lock.json"
  if [ ! -f "$stamp" ] || [ "$dir/package-lock.json" -nt "$stamp" ]; then
    echo "setup: npm ci in $dir"
    (cd "$dir" && npm ci --no-audit --no-fund --loglevel=error)
  fi
done
