#!/usr/bin/env node
// Validate glTF 2.0 files (.glb or .gltf) with the Khronos glTF-Validator.
//
//   node tools/validate_gltf.mjs FILE...
//
// Prints one line per file: OK/FAIL, the counts of errors, warnings, infos
// and hints, then up to MAX_SHOWN error messages and warning messages, each
// indented on its own line. Exit status: 0 if no file has errors, 1 if any
// file has errors or cannot be read, 2 for bad usage.
//
// tools/validate_gltf.sh wraps this: it installs the validator (npm ci) when
// tools/node_modules is missing and finds the files under directories.

import { readFile } from 'node:fs/promises';
import path from 'node:path';
import validator from 'gltf-validator';

const MAX_SHOWN = 5;

function describe(m) {
  const where = m.pointer ? ` at ${m.pointer}` : m.offset !== undefined ? ` at byte ${m.offset}` : '';
  return `${m.code}${where}: ${m.message}`;
}

async function validateFile(file) {
  const bytes = new Uint8Array(await readFile(file));
  const report = await validator.validateBytes(bytes, {
    uri: path.basename(file),
    maxIssues: 0,
    externalResourceFunction: (uri) =>
      readFile(path.resolve(path.dirname(file), decodeURIComponent(uri))).then(
        (data) => new Uint8Array(data),
      ),
  });
  const { numErrors, numWarnings, numInfos, numHints, messages } = report.issues;
  const status = numErrors > 0 ? 'FAIL' : 'OK  ';
  console.log(
    `${status} ${file}: ${numErrors} errors, ${numWarnings} warnings, ${numInfos} infos, ${numHints} hints`,
  );
  for (const [severity, label] of [[0, 'error'], [1, 'warning']]) {
    const shown = messages.filter((m) => m.severity === severity);
    for (const m of shown.slice(0, MAX_SHOWN)) console.log(`    ${label}: ${describe(m)}`);
    if (shown.length > MAX_SHOWN) console.log(`    ... ${shown.length - MAX_SHOWN} more ${label}s`);
  }
  return numErrors === 0;
}

const files = process.argv.slice(2);
if (files.length === 0) {
  console.error('usage: node validate_gltf.mjs FILE.glb|FILE.gltf ...');
  process.exit(2);
}
let ok = true;
for (const file of files) {
  try {
    ok = (await validateFile(file)) && ok;
  } catch (e) {
    console.log(`FAIL ${file}: ${e && e.message ? e.message : e}`);
    ok = false;
  }
}
process.exit(ok ? 0 : 1);
