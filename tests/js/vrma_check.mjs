// A real-client check of bvhfit's VRM Animation output, with none of bvhfit's code: loads
// the .vrma with @pixiv/three-vrm-animation (VRMAnimationLoaderPlugin), the avatar with
// @pixiv/three-vrm (VRMLoaderPlugin), makes the clip with createVRMAnimationClip, plays it
// with three.js's AnimationMixer on the avatar, plays the source .bvh (BVHLoader) at the
// same times, and compares world-space segment directions.
//
//   node vrma_check.mjs --modules DIR --source SRC.bvh --vrma OUT.vrma --vrm AVATAR.vrm
//        [--samples 40] [--source-rotate-x DEG]
//
// DIR holds node_modules/{three,@pixiv/three-vrm,@pixiv/three-vrm-animation} (tools/setup.sh
// installs pinned versions there). The source joint of each VRM bone is the .vrma node
// the bone names (bvhfit names them after the source joints). Segments: along the chains
// that the VRM T-pose fixes (spine to head, shoulder to hand to the middle finger, each finger,
// upper leg to foot), each bone to the next bone of its chain when the .vrma and the
// avatar both have the two; plus "hips left" (right upper leg -> left upper leg), the
// hips' turn. The avatar's segment is between its raw (skinned) bones, after
// vrm.update. Feet, toes and thumbs keep the source's rest relation to their parent
// (the VRM T-pose does not fix them), so their directions depend on each avatar's rest
// and are listed as skipped. Prints one JSON object:
// {"pairs":[{"segment":..,"source":..,"mean":..,"p95":..,"max":..}],"skipped":[{"segment":..,"why":..}],
//  "mean":..,"times":N,"hips":{"rest_height":..,"min_height":..,"max_height":..}}
// Angles in degrees; hips heights are the avatar's hips above its rest floor in metres.
import fs from 'node:fs';
import path from 'node:path';
import { pathToFileURL } from 'node:url';

function parseArgs(argv) {
  const args = { samples: 40, sourceRotateX: 0 };
  for (let i = 2; i < argv.length; i += 2) {
    const key = argv[i], value = argv[i + 1];
    if (value === undefined) throw new Error(`${key}: missing value`);
    if (key === '--modules') args.modules = value;
    else if (key === '--source') args.source = value;
    else if (key === '--vrma') args.vrma = value;
    else if (key === '--vrm') args.vrm = value;
    else if (key === '--samples') args.samples = Number(value);
    else if (key === '--source-rotate-x') args.sourceRotateX = Number(value);
    else throw new Error(`unknown option ${key}`);
  }
  for (const k of ['modules', 'source', 'vrma', 'vrm']) if (!args[k]) throw new Error(`--${k} is required`);
  return args;
}

function stats(values) {
  const sorted = [...values].sort((a, b) => a - b);
  const mean = values.reduce((s, v) => s + v, 0) / values.length;
  const p95 = sorted[Math.min(sorted.length - 1, Math.floor(0.95 * (sorted.length - 1) + 0.5))];
  return { mean, p95, max: sorted[sorted.length - 1] };
}

// The chains the VRM T-pose fixes: each bone with the bones its segment may end at.
function chainSegments() {
  const out = [];
  const torso = ['spine', 'chest', 'upperChest', 'neck', 'head'];
  for (let i = 0; i + 1 < torso.length; ++i) out.push([torso[i], torso.slice(i + 1)]);
  for (const side of ['left', 'right']) {
    out.push([`${side}Shoulder`, [`${side}UpperArm`]]);
    out.push([`${side}UpperArm`, [`${side}LowerArm`]]);
    out.push([`${side}LowerArm`, [`${side}Hand`]]);
    // The VRM T-pose puts the middle finger on the hand's axis; the others sit beside it.
    out.push([`${side}Hand`, [`${side}MiddleProximal`]]);
    for (const f of ['Index', 'Middle', 'Ring', 'Little']) {
      out.push([`${side}${f}Proximal`, [`${side}${f}Intermediate`]]);
      out.push([`${side}${f}Intermediate`, [`${side}${f}Distal`]]);
    }
    out.push([`${side}UpperLeg`, [`${side}LowerLeg`]]);
    out.push([`${side}LowerLeg`, [`${side}Foot`]]);
  }
  return out;
}
const kNotFixed = ['Foot', 'Toes', 'ThumbMetacarpal', 'ThumbProximal', 'ThumbDistal'];

async function loadGltf(GLTFLoader, bytes, plugin) {
  const loader = new GLTFLoader();
  loader.register(plugin);
  const buffer = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
  return new Promise((resolve, reject) => loader.parse(buffer, '', resolve, reject));
}

async function main() {
  const args = parseArgs(process.argv);
  const modules = path.resolve(args.modules, 'node_modules');
  const load = (rel) => import(pathToFileURL(path.join(modules, rel)).href);
  const THREE = await load('three/build/three.module.js');
  const { GLTFLoader } = await load('three/examples/jsm/loaders/GLTFLoader.js');
  const { BVHLoader } = await load('three/examples/jsm/loaders/BVHLoader.js');
  const { VRMLoaderPlugin } = await load('@pixiv/three-vrm/lib/three-vrm.module.js');
  const { VRMAnimationLoaderPlugin, createVRMAnimationClip } =
    await load('@pixiv/three-vrm-animation/lib/three-vrm-animation.module.js');

  const avatar = await loadGltf(GLTFLoader, fs.readFileSync(args.vrm), (parser) => new VRMLoaderPlugin(parser));
  const vrm = avatar.userData.vrm;
  if (!vrm) throw new Error(`${args.vrm}: VRMLoaderPlugin found no VRM`);
  const anim = await loadGltf(GLTFLoader, fs.readFileSync(args.vrma), (parser) => new VRMAnimationLoaderPlugin(parser));
  const vrmAnimations = anim.userData.vrmAnimations;
  if (!vrmAnimations || !vrmAnimations.length) throw new Error(`${args.vrma}: VRMAnimationLoaderPlugin found no VRM Animation`);
  const clip = createVRMAnimationClip(vrmAnimations[0], vrm);

  // The .vrma's own JSON says which node is which bone; its node names are the source's joints.
  const json = anim.parser.json;
  const humanBones = json.extensions.VRMC_vrm_animation.humanoid.humanBones;
  const sourceName = new Map(Object.entries(humanBones).map(([label, b]) => [label, json.nodes[b.node].name]));

  const bvh = new BVHLoader().parse(fs.readFileSync(args.source, 'utf8'));
  const sourceRoot = new THREE.Group();
  sourceRoot.add(bvh.skeleton.bones[0]);
  sourceRoot.rotation.x = THREE.MathUtils.degToRad(args.sourceRotateX);
  const sourceBone = new Map();
  sourceRoot.traverse((o) => { if (o.isBone && !sourceBone.has(o.name)) sourceBone.set(o.name, o); });
  const source = (label) => sourceBone.get(sourceName.get(label));
  const raw = (label) => vrm.humanoid.getRawBoneNode(label);
  const both = (label) => sourceName.has(label) && source(label) && raw(label);

  const segments = [];
  const skipped = [];
  for (const [from, tails] of chainSegments()) {
    if (!both(from)) continue;
    const to = tails.find((t) => sourceName.has(t));
    if (!to) {
      if (from.endsWith('Hand')) skipped.push({ segment: from, why: 'the .vrma has no middle finger: nothing fixes the hand axis' });
      continue;
    }
    if (!both(to)) {
      skipped.push({ segment: `${from}->${to}`, why: 'the avatar or the source lacks the bone' });
      continue;
    }
    segments.push({ name: `${from}->${to}`, from, to, angles: [] });
  }
  if (both('leftUpperLeg') && both('rightUpperLeg')) {
    segments.push({ name: 'hips left (rightUpperLeg->leftUpperLeg)', from: 'rightUpperLeg', to: 'leftUpperLeg', angles: [] });
  }
  for (const label of sourceName.keys()) {
    if (kNotFixed.some((k) => label.endsWith(k))) {
      skipped.push({ segment: label, why: 'not fixed by the VRM T-pose: keeps the source rest relation to its parent' });
    }
  }

  const sourceMixer = new THREE.AnimationMixer(sourceRoot);
  sourceMixer.clipAction(bvh.clip).play();
  const mixer = new THREE.AnimationMixer(vrm.scene);
  mixer.clipAction(clip).play();

  vrm.scene.updateMatrixWorld(true);
  const hipsRest = raw('hips').getWorldPosition(new THREE.Vector3()).y;
  const hipsHeights = [];
  const duration = Math.min(bvh.clip.duration, clip.duration);
  const samples = Math.max(2, args.samples);
  const a = new THREE.Vector3(), b = new THREE.Vector3(), c = new THREE.Vector3(), d = new THREE.Vector3();
  for (let k = 0; k < samples; ++k) {
    const t = (duration * k) / (samples - 1) * 0.999;
    sourceMixer.setTime(t);
    mixer.setTime(t);
    vrm.update(0);  // normalized bones -> raw bones
    sourceRoot.updateMatrixWorld(true);
    vrm.scene.updateMatrixWorld(true);
    for (const s of segments) {
      source(s.to).getWorldPosition(b).sub(source(s.from).getWorldPosition(a));
      raw(s.to).getWorldPosition(d).sub(raw(s.from).getWorldPosition(c));
      if (b.lengthSq() > 0 && d.lengthSq() > 0) s.angles.push(THREE.MathUtils.radToDeg(b.angleTo(d)));
    }
    hipsHeights.push(raw('hips').getWorldPosition(a).y);
  }
  const out = { times: samples, pairs: [], skipped };
  let sum = 0;
  for (const s of segments) {
    if (!s.angles.length) {
      skipped.push({ segment: s.name, why: 'zero length in the source or the avatar' });
      continue;
    }
    const st = stats(s.angles);
    out.pairs.push({ segment: s.name, source: `${sourceName.get(s.from)}->${sourceName.get(s.to)}`, ...st });
    sum += st.mean;
  }
  out.mean = out.pairs.length ? sum / out.pairs.length : null;
  out.hips = { rest_height: hipsRest, min_height: Math.min(...hipsHeights), max_height: Math.max(...hipsHeights) };
  process.stdout.write(JSON.stringify(out) + '\n');
}

main().catch((e) => {
  process.stderr.write(`vrma_check: ${e && e.stack ? e.stack : e}\n`);
  process.exit(2);
});
