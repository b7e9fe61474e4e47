// The Khronos glTF-Validator on glb files: `node validate.mjs FILE...` prints one JSON line
// per file: {"file", "errors", "warnings", "infos", "hints", "messages": [...]} (messages of
// severity error, warning and info; code, message, pointer). Exit status 0 whatever it finds:
// the caller decides.
import { readFile } from "node:fs/promises";
import validator from "gltf-validator";

for (const file of process.argv.slice(2)) {
  const data = new Uint8Array(await readFile(file));
  const report = await validator.validateBytes(data, { maxIssues: 200 });
  const issues = report.issues;
  const severities = ["error", "warning", "info", "hint"];
  const messages = issues.messages
    .filter((m) => m.severity <= 2)
    .map((m) => ({ severity: severities[m.severity], code: m.code, message: m.message, pointer: m.pointer }));
  console.log(JSON.stringify({
    file,
    errors: issues.numErrors,
    warnings: issues.numWarnings,
    infos: issues.numInfos,
    hints: issues.numHints,
    messages,
  }));
}
