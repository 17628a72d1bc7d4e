// The peer of `bvhfit-bench retarget`: three.js doing what `bvhfit retarget` does for a
// three.js user, timed inside Node (start-up and module loading excluded):
//   parse    = BVHLoader.parse of the clip's text + GLTFLoader.parse of the rig's GLB
//              (images, textures and samplers dropped first: no DOM in Node, and
//              bvhfit never decodes images either; file reads are not timed)
//   retarget = SkeletonUtils.retargetClip(target skinned mesh, BVH skeleton, clip,
//              { names, hip }) at the clip's own frame rate (every frame)
//
//   node three_retarget.mjs --three DIR --source SRC.bvh --target RIG.glb --names NAMES.json [--reps 5]
//
// DIR holds node_modules/three. NAMES.json maps target bone names to source bone names
// (the bench writes bvhfit's mapping). Prints {"parse_s":..,"retarget_s":..,"frames":..,
// "tracks":..}: the best of --reps for each.
import fs from 'node:fs';
import path from 'node:path';
import { pathToFileURL } from 'node:url';

function parseArgs(argv) {
  const args = { reps: 5 };
  for (let i = 2; i < argv.length; i += 2) {
    const key = argv[i], value = argv[i + 1];
    if (value === undefined) throw new Error(`${key}: missing value`);
    if (key === '--three') args.three = value;
    else if (key === '--source') args.source = value;
    else if (key === '--target') args.target = value;
    else if (key === '--names') args.names = value;
    else if (key === '--reps') args.reps = Number(value);
    else throw new Error(`unknown option ${key}`);
  }
  for (const k of ['three', 'source', 'target', 'names']) if (!args[k]) throw new Error(`--${k} is required`);
  return args;
}

// The GLB without images, textures and samplers (materials keep only their names).
function glbWithoutImages(bytes) {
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
  for (const key of ['images', 'textures', 'samplers']) delete json[key];
  if (json.materials) json.materials = json.materials.map((m) => ({ name: m.name }));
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
    o.setUint32(20 + jsonLength, binLength, true);
    o.setUint32(24 + jsonLength, 0x004e4942, true);
    out.set(bin, 28 + jsonLength);
  }
  return out.buffer;
}

async function main() {
  const args = parseArgs(process.argv);
  const root = path.resolve(args.three, 'node_modules', 'three');
  const load = (p) => import(pathToFileURL(path.join(root, p)).href);
  const { GLTFLoader } = await load('examples/jsm/loaders/GLTFLoader.js');
  const { BVHLoader } = await load('examples/jsm/loaders/BVHLoader.js');
  const SkeletonUtils = await load('examples/jsm/utils/SkeletonUtils.js');
  const names = JSON.parse(fs.readFileSync(args.names, 'utf8'));
  const bvhText = fs.readFileSync(args.source, 'utf8');
  const glbBytes = fs.readFileSync(args.target);
  const hip = names.Hips !== undefined ? 'Hips' : Object.keys(names)[0];

  let bestParse = Infinity, bestRetarget = Infinity, frames = 0, tracks = 0;
  for (let r = 0; r < args.reps; ++r) {
    const t0 = performance.now();
    const bvh = new BVHLoader().parse(bvhText);
    const gltf = await new Promise((resolve, reject) => new GLTFLoader().parse(glbWithoutImages(glbBytes), '', resolve, reject));
    const t1 = performance.now();
    let mesh = null;
    gltf.scene.traverse((o) => { if (o.isSkinnedMesh && !mesh) mesh = o; });
    if (!mesh) throw new Error(`${args.target}: no skinned mesh`);
    const clip = SkeletonUtils.retargetClip(mesh, bvh.skeleton, bvh.clip, { names, hip });
    const t2 = performance.now();
    bestParse = Math.min(bestParse, (t1 - t0) / 1e3);
    bestRetarget = Math.min(bestRetarget, (t2 - t1) / 1e3);
    frames = clip.tracks.length ? clip.tracks[0].times.length : 0;
    tracks = clip.tracks.length;
  }
  console.log(JSON.stringify({ parse_s: bestParse, retarget_s: bestRetarget, frames, tracks }));
}

main().catch((e) => { console.error(e.message); process.exit(1); });
