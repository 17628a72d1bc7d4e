// three.js in Node for the scripts that judge or time bvhfit the way a three.js user
// would (tests/js/three_check.mjs, tools/bench/three_retarget.mjs): the pinned three.js
// under DIR/node_modules/three, and a .glb parsed by GLTFLoader without its images.
import path from 'node:path';
import { pathToFileURL } from 'node:url';

// A function importing `relative` (e.g. 'examples/jsm/loaders/GLTFLoader.js') from the
// three.js installed in DIR/node_modules/three.
export function threeImporter(dir) {
  const root = path.resolve(dir, 'node_modules', 'three');
  return (relative) => import(pathToFileURL(path.join(root, relative)).href);
}

// The importer and the two loaders both scripts read files with.
export async function loadThreeLoaders(dir) {
  const load = threeImporter(dir);
  const { GLTFLoader } = await load('examples/jsm/loaders/GLTFLoader.js');
  const { BVHLoader } = await load('examples/jsm/loaders/BVHLoader.js');
  return { load, GLTFLoader, BVHLoader };
}

// The GLB with images, textures and samplers removed, materials emptied (names kept) and
// texture/material extensions no longer listed, so that GLTFLoader never needs an image
// decoder (there is no DOM in Node, and decoding textures is not what is judged or timed).
export function glbWithoutImages(bytes) {
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  if (view.getUint32(0, true) !== 0x46546c67) throw new Error('not a GLB file');
  let offset = 12, json = null, bin = null;
  while (offset + 8 <= bytes.byteLength) {
    const length = view.getUint32(offset, true), type = view.getUint32(offset + 4, true);
    const chunk = bytes.subarray(offset + 8, offset + 8 + length);
    if (type === 0x4e4f534a) json = JSON.parse(new TextDecoder().decode(chunk));
    else if (type === 0x004e4942) bin = chunk;
    offset += 8 + length;
  }
  if (!json) throw new Error('GLB without a JSON chunk');
  delete json.images;
  delete json.textures;
  delete json.samplers;
  if (json.materials) json.materials = json.materials.map((m) => ({ name: m.name }));
  const textureExtension = (e) => e.startsWith('KHR_texture') || e.startsWith('EXT_texture') || e.startsWith('KHR_materials');
  if (json.extensionsUsed) json.extensionsUsed = json.extensionsUsed.filter((e) => !textureExtension(e));
  if (json.extensionsRequired) json.extensionsRequired = json.extensionsRequired.filter((e) => !textureExtension(e));
  const pad = (n) => (n + 3) & ~3;
  const jsonBytes = new TextEncoder().encode(JSON.stringify(json));
  const jsonLength = pad(jsonBytes.length), binLength = bin ? pad(bin.length) : 0;
  const total = 12 + 8 + jsonLength + (bin ? 8 + binLength : 0);
  const out = new Uint8Array(total);
  const o = new DataView(out.buffer);
  o.setUint32(0, 0x46546c67, true);
  o.setUint32(4, 2, true);
  o.setUint32(8, total, true);
  o.setUint32(12, jsonLength, true);
  o.setUint32(16, 0x4e4f534a, true);
  out.fill(0x20, 20, 20 + jsonLength);
  out.set(jsonBytes, 20);
  if (bin) {
    const b = 20 + jsonLength;
    o.setUint32(b, binLength, true);
    o.setUint32(b + 4, 0x004e4942, true);
    out.set(bin, b + 8);
  }
  return out.buffer;
}

// GLTFLoader.parse of the .glb `bytes` without its images: the loaded glTF.
export function parseGlbWithoutImages(GLTFLoader, bytes) {
  return new Promise((resolve, reject) => new GLTFLoader().parse(glbWithoutImages(bytes), '', resolve, reject));
}
