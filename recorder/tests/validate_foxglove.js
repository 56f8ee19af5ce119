// Validates the recorder's Foxglove views against the JSON schemas as npm publishes
// them, independently of the copies vendored in recorder/assets.
//
//   node validate_foxglove.js <npm dir> validate <own schema files...>  < lines
//     Each stdin line is {"schema": name, "message": value}. A foxglove.* name takes
//     the schema of @foxglove/schemas/jsonschema installed in <npm dir>; any other
//     name one of the own schema files (a JSON Schema whose title is the name).
//     Prints {"validated": n, "failures": [{"line", "schema", "errors"}]}.
//   node validate_foxglove.js <npm dir> dump <Name...>
//     Prints {Name: JSON.stringify(schema, null, 2) + "\n"}: the text vendored.
//
// Foxglove's schemas allow keys they do not name, and Foxglove then ignores them, so a
// misspelt field would pass and show nothing: every key of a message must also be one
// its schema names (an "unknown key" error).
"use strict";
const fs = require("fs");
const path = require("path");

const [dir, mode, ...rest] = process.argv.slice(2);
const need = (name) => require(require.resolve(name, { paths: [dir] }));
const foxglove = need("@foxglove/schemas/jsonschema");

function foxgloveSchema(name) {
  const short = name.startsWith("foxglove.") ? name.slice("foxglove.".length) : null;
  return short !== null && Object.hasOwn(foxglove, short) ? foxglove[short] : null;
}

if (mode === "dump") {
  const out = {};
  for (const name of rest) {
    const s = foxgloveSchema("foxglove." + name);
    if (s === null) throw new Error(`no foxglove.${name} in @foxglove/schemas`);
    out[name] = JSON.stringify(s, null, 2) + "\n";
  }
  process.stdout.write(JSON.stringify(out));
  process.exit(0);
}
if (mode !== "validate") throw new Error(`unknown mode ${mode}`);

const Ajv = need("ajv");
const addFormats = need("ajv-formats");
const ajv = new Ajv({ allErrors: true, strictTypes: false });
addFormats(ajv);

const own = new Map();
for (const file of rest) {
  const schema = JSON.parse(fs.readFileSync(file, "utf8"));
  own.set(schema.title, schema);
}
const compiled = new Map();
function validator(name) {
  if (!compiled.has(name)) {
    const schema = foxgloveSchema(name) ?? own.get(name) ?? null;
    compiled.set(name, schema && { schema, check: ajv.compile(schema) });
  }
  return compiled.get(name);
}

// The keys of `value` that `schema` does not name, as JSON pointers.
function unknownKeys(schema, value, at, out) {
  if (schema === null || typeof schema !== "object" || value === null) return out;
  if (schema.type === "object" && schema.properties && typeof value === "object") {
    for (const [key, v] of Object.entries(value)) {
      if (!Object.hasOwn(schema.properties, key)) out.push(`${at}/${key}: unknown key`);
      else unknownKeys(schema.properties[key], v, `${at}/${key}`, out);
    }
  } else if (schema.type === "array" && schema.items && Array.isArray(value)) {
    value.forEach((v, i) => unknownKeys(schema.items, v, `${at}/${i}`, out));
  }
  return out;
}

const lines = fs.readFileSync(0, "utf8").split("\n").filter((l) => l.trim() !== "");
let validated = 0;
const failures = [];
lines.forEach((line, i) => {
  const { schema: name, message } = JSON.parse(line);
  const v = validator(name);
  if (!v) {
    failures.push({ line: i, schema: name, errors: ["no such schema"] });
    return;
  }
  validated += 1;
  const errors = v.check(message)
    ? []
    : v.check.errors.map((e) => `${e.instancePath} ${e.message} ${JSON.stringify(e.params)}`);
  if (name.startsWith("foxglove.")) unknownKeys(v.schema, message, "", errors);
  if (errors.length > 0) failures.push({ line: i, schema: name, errors });
});
process.stdout.write(JSON.stringify({ validated, failures }));
