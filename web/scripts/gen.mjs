// Generates src/gen/ (TypeScript, protobuf-es) from ../proto with Debian's protoc and the
// protoc-gen-es plugin from node_modules. Run by `npm run build`; src/gen is not committed.
import { execFileSync } from "node:child_process";
import { existsSync, mkdirSync, readdirSync, rmSync } from "node:fs";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";

const web = join(dirname(fileURLToPath(import.meta.url)), "..");
const protoRoot = join(web, "..", "proto");
const out = join(web, "src", "gen");
const files = readdirSync(join(protoRoot, "ttvision", "v1"))
  .filter((f) => f.endsWith(".proto"))
  .map((f) => `ttvision/v1/${f}`);

const plugin = join(web, "node_modules", ".bin", "protoc-gen-es");
if (!existsSync(plugin)) {
  console.error("web: node_modules is missing: run scripts/setup.sh (it runs npm ci in web/)");
  process.exit(1);
}
rmSync(out, { recursive: true, force: true });
mkdirSync(out, { recursive: true });
try {
  execFileSync(
    "protoc",
    [`--plugin=protoc-gen-es=${plugin}`, `--es_out=${out}`, "--es_opt=target=ts", `-I${protoRoot}`, ...files],
    { stdio: "inherit" },
  );
} catch (e) {
  console.error(`gen: protoc failed (${e.message}); is protobuf-compiler installed and npm ci run in web/?`);
  process.exit(1);
}
