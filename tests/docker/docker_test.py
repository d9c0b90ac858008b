"""The Docker image kept in step with the set-up script, without a Docker engine: the awk
filters the Dockerfile runs over scripts/packages.txt are run here and compared with what
scripts/setup.sh installs (--list); the runtime stage must hold the package of every library
the ttvision binary links; the compose file must match the image's volumes and port."""

import argparse
import os
import re
import subprocess
import sys
import unittest

import yaml  # Debian: python3-yaml

ARGS = None
ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
BASE = {"libc6", "libstdc++6", "libgcc-s1"}  # in every Debian image


def read(path):
    with open(os.path.join(ROOT, path)) as f:
        return f.read()


def list_kind(kind):
    out = []
    for line in read("scripts/packages.txt").splitlines():
        fields = line.split()
        if len(fields) == 2 and fields[0] == kind:
            out.append(fields[1])
    return out


def dockerfile_stages():
    """[(stage text)] split at FROM."""
    text = read("docker/Dockerfile").replace("\\\n", " ")
    return [s for s in re.split(r"^FROM ", text, flags=re.M)[1:]]


def awk_outputs(stage):
    """What each `awk '...' /tmp/packages.txt` in a stage prints, run over the real list."""
    outputs = []
    for program in re.findall(r"awk '([^']*)' /tmp/packages\.txt", stage):
        out = subprocess.run(["awk", program, os.path.join(ROOT, "scripts", "packages.txt")],
                             capture_output=True, text=True, check=True).stdout
        outputs.append(out.split())
    return outputs


class DockerTest(unittest.TestCase):
    def test_the_image_installs_what_setup_installs_less_the_tests(self):
        build, runtime = dockerfile_stages()
        build_apt, build_npm = awk_outputs(build)
        (runtime_apt,) = awk_outputs(runtime)
        listed = subprocess.run([os.path.join(ROOT, "scripts", "setup.sh"), "--list"], capture_output=True,
                                text=True, check=True).stdout.split("\n")
        setup_apt = {line[4:] for line in listed if line.startswith("apt ")}
        setup_npm = {line[4:] for line in listed if line.startswith("npm ")}
        test_only = set(list_kind("test"))
        self.assertEqual(set(build_apt) | set(runtime_apt), setup_apt - test_only)
        self.assertEqual(set(build_apt) & test_only, set())
        self.assertEqual(sorted(runtime_apt), sorted(list_kind("run")))
        self.assertEqual(set(build_npm), setup_npm - set(list_kind("npm-test")))
        self.assertIn("web", build_npm)
        self.assertIn("ninja -C /build -j2 ttvision web", build)
        print("image: %d build packages, %d runtime packages, npm %s; setup installs %d (%d test-only)" %
              (len(build_apt), len(runtime_apt), build_npm, len(setup_apt), len(test_only)), file=sys.stderr)

    def test_the_runtime_stage_holds_every_library_ttvision_links(self):
        run = set(list_kind("run"))
        depends = set()
        for package in run:
            out = subprocess.run(["dpkg-query", "-W", "-f=${Depends}", package], capture_output=True, text=True)
            self.assertEqual(out.returncode, 0, "%s is not installed here: %s" % (package, out.stderr))
            depends |= {d.strip().split()[0] for d in re.split(r"[,|]", out.stdout) if d.strip()}
        ldd = subprocess.run(["ldd", ARGS.binary], capture_output=True, text=True, check=True).stdout
        resolved = dict(re.findall(r"^\s*(\S+) => (\S+)", ldd, flags=re.M))
        needed = re.findall(r"\(NEEDED\)\s+Shared library: \[(\S+)\]",
                            subprocess.run(["readelf", "-d", ARGS.binary], capture_output=True, text=True,
                                           check=True).stdout)
        self.assertGreater(len(needed), 5)
        for library in needed:
            path = os.path.realpath(resolved[library])
            # Debian 12 is usr-merged: dpkg may know the file under /lib rather than /usr/lib.
            for candidate in (path, re.sub(r"^/usr/lib/", "/lib/", path), resolved[library]):
                owner = subprocess.run(["dpkg", "-S", candidate], capture_output=True, text=True)
                if owner.returncode == 0:
                    break
            self.assertEqual(owner.returncode, 0, "no package owns %s" % path)
            package = owner.stdout.split(":")[0]
            self.assertTrue(package in run or package in BASE or package in depends,
                            "%s (%s) is linked but its package %s is not a run line of scripts/packages.txt"
                            % (library, path, package))

    def test_compose_matches_the_image(self):
        compose = yaml.safe_load(read("docker/compose.yaml"))
        service = compose["services"]["ttvision"]
        self.assertEqual(service["build"]["dockerfile"], "docker/Dockerfile")
        self.assertTrue(os.path.exists(os.path.join(ROOT, "docker", service["build"]["context"], "docker",
                                                    "Dockerfile")))
        self.assertIn("8080:8080", service["ports"])
        self.assertIn("TTVISION_TOKEN", service["environment"])
        image_volumes = set(re.search(r'^VOLUME \[(.*)\]', read("docker/Dockerfile"), flags=re.M).group(1)
                            .replace('"', "").replace(" ", "").split(","))
        mounted = {v.split(":")[1] for v in service["volumes"]}
        self.assertEqual(mounted, image_volumes)
        self.assertIn("/healthz", service["healthcheck"]["test"][1])
        self.assertIn("USER ttvision", read("docker/Dockerfile"))


if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    parser.add_argument("--binary", required=True)
    ARGS, rest = parser.parse_known_args()
    unittest.main(argv=[sys.argv[0]] + rest, verbosity=2)
