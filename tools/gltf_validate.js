#!/usr/bin/env node
// Validates one glTF 2.0 file with the Khronos glTF-Validator (npm "gltf-validator").
// Usage: node tools/gltf_validate.js FILE... [--modules DIR]
//   DIR: a node_modules folder holding gltf-validator (tools/setup.sh installs it into
//   <build>/node_modules-gltf/node_modules); else GLTF_VALIDATOR_MODULES, else node's own
//   resolution. Per file prints "FILE: errors=N warnings=N infos=N hints=N" and then each
//   error; exits 0 when no file has errors, 1 when one has, 2 when a file or the
//   validator is missing.
'use strict';
const fs = require('fs');
const path = require('path');

const args = process.argv.slice(2);
const files = [];
let modules = process.env.GLTF_VALIDATOR_MODULES || null;
for (let i = 0; i < args.length; ++i) {
  if (args[i] === '--modules') modules = args[++i];
  else files.push(args[i]);
}
if (files.length === 0) {
  console.error('usage: gltf_validate.js FILE... [--modules DIR]');
  process.exit(2);
}
let validator;
try {
  validator = modules ? require(path.resolve(modules, 'gltf-validator')) : require('gltf-validator');
} catch (e) {
  console.error('gltf_validate: cannot load gltf-validator (run tools/setup.sh): ' + e.message);
  process.exit(2);
}
async function validate(file) {
  const bytes = fs.readFileSync(file);
  const report = await validator.validateBytes(new Uint8Array(bytes), {
    uri: path.basename(file),
    maxIssues: 0,  // report everything
    externalResourceFunction: (uri) => new Promise((resolve, reject) => {
      fs.readFile(path.resolve(path.dirname(file), decodeURIComponent(uri)), (err, data) => err ? reject(err.toString()) : resolve(data));
    }),
  });
  const i = report.issues;
  console.log(`${file}: errors=${i.numErrors} warnings=${i.numWarnings} infos=${i.numInfos} hints=${i.numHints}`);
  for (const m of i.messages) {
    if (m.severity === 0) console.log(`  error ${m.code} ${m.pointer || ''}: ${m.message}`);
  }
  return i.numErrors;
}

(async () => {
  let code = 0;
  for (const file of files) {
    try {
      if (await validate(file) > 0) code = Math.max(code, 1);
    } catch (e) {
      console.log(`${file}: gltf_validate: ${e}`);
      code = 2;
    }
  }
  process.exit(code);
})();
