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

import { loadThreeLoaders, parseGlbWithoutImages } from '../../tests/js/three_load.mjs';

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

async function main() {
  const args = parseArgs(process.argv);
  const { load, GLTFLoader, BVHLoader } = await loadThreeLoaders(args.three);
  const SkeletonUtils = await load('examples/jsm/utils/SkeletonUtils.js');
  const names = JSON.parse(fs.readFileSync(args.names, 'utf8'));
  const bvhText = fs.readFileSync(args.source, 'utf8');
  const glbBytes = fs.readFileSync(args.target);
  const hip = names.Hips !== undefined ? 'Hips' : Object.keys(names)[0];

  let bestParse = Infinity, bestRetarget = Infinity, frames = 0, tracks = 0;
  for (let r = 0; r < args.reps; ++r) {
    const t0 = performance.now();
    const bvh = new BVHLoader().parse(bvhText);
    const gltf = await parseGlbWithoutImages(GLTFLoader, glbBytes);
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
