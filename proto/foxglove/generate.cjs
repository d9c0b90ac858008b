// Writes foxglove/<Name>.proto for the Foxglove schemas ttvision publishes and every schema they
// use, from the npm package @foxglove/schemas (its schema definitions and its own protobuf
// generator, the one the Foxglove SDK's .proto files come from), into OUT_DIR.
//
//   node generate.cjs OUT_DIR Name...
//
// The names must be exactly the closure of what is used (proto/CMakeLists.txt lists the files it
// compiles): a name missing or extra is an error naming it, so a new @foxglove/schemas version
// that adds a dependency fails the build instead of leaving an import unresolved.
"use strict";
const fs = require("fs");
const path = require("path");
const { foxgloveMessageSchemas, foxgloveEnumSchemas, generateProto } = require("@foxglove/schemas/internal");

const [outDir, ...names] = process.argv.slice(2);
if (!outDir || names.length === 0) {
  console.error("usage: node generate.cjs OUT_DIR Name...");
  process.exit(2);
}
const roots = ["SceneUpdate", "FrameTransforms", "CompressedImage", "CameraCalibration"];
const closure = new Set();
function visit(name) {
  const schema = foxgloveMessageSchemas[name];
  if (schema === undefined) throw new Error(`@foxglove/schemas has no schema ${name}`);
  if (schema.protoEquivalent !== undefined || closure.has(name)) return;  // google.protobuf.*
  closure.add(name);
  for (const field of schema.fields) {
    if (field.type.type === "nested") visit(field.type.schema.name);
  }
}
roots.forEach(visit);
const listed = new Set(names);
const missing = [...closure].filter((n) => !listed.has(n));
const extra = names.filter((n) => !closure.has(n));
if (missing.length > 0 || extra.length > 0) {
  console.error(`generate.cjs: the schema list is not the closure of ${roots.join(", ")}:` +
    (missing.length ? ` missing ${missing.join(", ")};` : "") + (extra.length ? ` not used ${extra.join(", ")}` : ""));
  process.exit(1);
}
fs.mkdirSync(path.join(outDir, "foxglove"), { recursive: true });
const enums = Object.values(foxgloveEnumSchemas);
for (const name of names) {
  const schema = foxgloveMessageSchemas[name];
  const text = generateProto(schema, enums.filter((e) => e.parentSchemaName === name));
  const file = path.join(outDir, "foxglove", `${name}.proto`);
  // Unchanged files keep their time stamp: nothing downstream rebuilds.
  if (!fs.existsSync(file) || fs.readFileSync(file, "utf8") !== text) fs.writeFileSync(file, text);
}
