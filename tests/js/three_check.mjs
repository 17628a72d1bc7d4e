// A real-client check of bvhfit's glTF output, independent of bvhfit's C++ code: loads
// the retargeted .glb with three.js's GLTFLoader and the source .bvh with its BVHLoader,
// plays both with AnimationMixer at the same times and measures world-space segment
// directions itself.
//
//   node three_check.mjs --three DIR --source SRC.bvh (--glb OUT.glb | --bvh OUT.bvh) --map MAP.json
//        [--animation NAME] [--samples 40] [--source-rotate-x DEG] [--target-rotate-x DEG]
//        [--target-rotate-y DEG] [--upright ROLE:ROLE]
//
// DIR holds node_modules/three (tools/setup.sh installs a pinned version there). MAP.json
// is `bvhfit map SRC TARGET --json`. Segments: for every mapped pair (s, t) whose source
// joint s has exactly one nearest mapped descendant s' (a chain, not a branching joint
// such as the hips, whose child directions depend on the proportions of each body), the
// segment s -> s' in the source against t -> t' in the target, both as world positions
// (t' may be a detached node, RobotExpressive's IK feet). --source-rotate-x turns the
// source's world about X first (a Z-up source: -90). --bvh: the output is a BVH (a BVH
// target's, read by BVHLoader like the source; no mesh, so no floor figures);
// --target-rotate-x, then --target-rotate-y, turn its world (a Z-up target written with
// Torque's C, x,y,z -> -x,z,y, back into the source's frame: -90 then 180). --upright Hips:Neck also reports
// the angle from +Y of the target nodes the map gives those roles (lying: ~90). Prints one JSON object:
// {"pairs":[{"source":..,"target":..,"mean":..,"p95":..,"max":..}],"skipped":[{"target":..,"why":..}],"mean":..,
//  "pair":{"mean":..,"p95":..,"max":..,"samples":N},
//  "upright":{"mean":..,"max":..},"floor":{"min_leg":..,"mean_leg":..,"rest_floor":..,"leg":..,"worst_time":..,
//  "worst_node":..,"legs_min_leg":..,"legs_worst_time":..,"legs_worst_node":..,"source_min_leg":..},"times":N}
// floor.min_leg / mean_leg: per sampled time the lowest skinned vertex minus its height
// as loaded (the rest floor), in target leg lengths (the Hips-role node's rest height
// above that floor), lowest and mean over the times; negative = below the floor. worst_node:
// the bone weighted most on the lowest vertex at the lowest time (worst_time, seconds).
// legs_*: the same over the legs' vertices only (weighted most to a node the map gives a
// leg role, or one below it), the figure issue 13's goal is on. source_min_leg: the source's
// own lowest bone against the floor it usually stands on, in its legs (a clip whose feet go
// below its own floor shows it here).
// Angles in degrees. Images in the .glb are dropped before parsing (no DOM in Node:
// texture decoding is not what is checked).
import fs from 'node:fs';
import path from 'node:path';

import { loadThreeLoaders, parseGlbWithoutImages } from './three_load.mjs';

function parseArgs(argv) {
  const args = { samples: 40, sourceRotateX: 0, targetRotateX: 0, targetRotateY: 0 };
  for (let i = 2; i < argv.length; i += 2) {
    const key = argv[i], value = argv[i + 1];
    if (value === undefined) throw new Error(`${key}: missing value`);
    if (key === '--three') args.three = value;
    else if (key === '--source') args.source = value;
    else if (key === '--glb') args.glb = value;
    else if (key === '--bvh') args.bvh = value;
    else if (key === '--target-rotate-x') args.targetRotateX = Number(value);
    else if (key === '--target-rotate-y') args.targetRotateY = Number(value);
    else if (key === '--map') args.map = value;
    else if (key === '--animation') args.animation = value;
    else if (key === '--samples') args.samples = Number(value);
    else if (key === '--source-rotate-x') args.sourceRotateX = Number(value);
    else if (key === '--upright') args.upright = value.split(':');
    else throw new Error(`unknown option ${key}`);
  }
  for (const k of ['three', 'source', 'map']) if (!args[k]) throw new Error(`--${k} is required`);
  if (!args.glb === !args.bvh) throw new Error('exactly one of --glb and --bvh is required');
  return args;
}

function stats(values) {
  const sorted = [...values].sort((a, b) => a - b);
  const mean = values.reduce((s, v) => s + v, 0) / values.length;
  const p95 = sorted[Math.min(sorted.length - 1, Math.floor(0.95 * (sorted.length - 1) + 0.5))];
  return { mean, p95, max: sorted[sorted.length - 1] };
}

async function main() {
  const args = parseArgs(process.argv);
  const { load, GLTFLoader, BVHLoader } = await loadThreeLoaders(args.three);
  const THREE = await load('build/three.module.js');

  const map = JSON.parse(fs.readFileSync(args.map, 'utf8'));
  const bvh = new BVHLoader().parse(fs.readFileSync(args.source, 'utf8'));
  const sourceRoot = new THREE.Group();
  sourceRoot.add(bvh.skeleton.bones[0]);
  sourceRoot.rotation.x = THREE.MathUtils.degToRad(args.sourceRotateX);
  let gltf = null, scene, clip;
  if (args.glb) {
    gltf = await parseGlbWithoutImages(GLTFLoader, fs.readFileSync(args.glb));
    scene = gltf.scene;
    const wanted = args.animation ?? path.basename(args.source).replace(/\.[^.]*$/, '');
    clip = gltf.animations.find((a) => a.name === wanted);
    if (!clip) throw new Error(`${args.glb}: no animation named '${wanted}' (has: ${gltf.animations.map((a) => a.name).join(', ')})`);
  } else {
    const out = new BVHLoader().parse(fs.readFileSync(args.bvh, 'utf8'));
    scene = new THREE.Group();
    scene.add(out.skeleton.bones[0]);
    scene.rotation.order = 'YXZ';  // x first, then y, on the bones' world
    scene.rotation.set(THREE.MathUtils.degToRad(args.targetRotateX), THREE.MathUtils.degToRad(args.targetRotateY), 0);
    clip = out.clip;
  }

  // Node lookup by name; three renames nothing it loads from BVH, and GLTFLoader keeps
  // node names but sanitises them (PropertyBinding.sanitizeNodeName) only for bindings.
  const sourceBone = new Map();
  sourceRoot.traverse((o) => { if (o.isBone && !sourceBone.has(o.name)) sourceBone.set(o.name, o); });
  const targetNode = new Map();
  scene.traverse((o) => {
    if (!targetNode.has(o.name)) targetNode.set(o.name, o);
    const original = gltf ? gltf.parser.associations.get(o) : undefined;
    if (original && original.nodes !== undefined) targetNode.set(`#${original.nodes}`, o);
  });
  const sanitized = (name) => THREE.PropertyBinding.sanitizeNodeName(name);
  // bvhfit names unnamed glTF nodes joint_<n> / node_<n> after their node index.
  const findTarget = (name) => {
    const found = targetNode.get(name) ?? targetNode.get(sanitized(name));
    if (found) return found;
    const m = /^(?:joint|node)_(\d+)$/.exec(name);
    return m ? targetNode.get(`#${m[1]}`) : undefined;
  };

  // Segments from the mapping: a source joint's nearest mapped descendants.
  const pairs = map.pairs.filter((p) => sourceBone.has(p.source_name) && findTarget(p.target_name));
  const mappedSource = new Map(pairs.map((p) => [p.source_name, p]));
  const nearestMapped = (bone) => {
    const out = [];
    for (const child of bone.children) {
      if (!child.isBone) continue;
      if (mappedSource.has(child.name)) out.push(mappedSource.get(child.name));
      else out.push(...nearestMapped(child));
    }
    return out;
  };
  const segments = [];
  for (const p of pairs) {
    const below = nearestMapped(sourceBone.get(p.source_name));
    if (below.length === 1) segments.push({ from: p, to: below[0], angles: [] });
  }

  const sourceMixer = new THREE.AnimationMixer(sourceRoot);
  sourceMixer.clipAction(bvh.clip).play();
  const targetMixer = new THREE.AnimationMixer(scene);

  // The target's rest floor: its lowest skinned vertex as loaded (before any animation).
  const skinned = [];
  scene.traverse((o) => { if (o.isSkinnedMesh) skinned.push(o); });
  // The legs' bones: the nodes the map gives a leg role (IK feet under the root have one
  // of their own) and everything below them. Issue 13's goal is on the lowest LEG vertex;
  // long arms may reach lower (floor.min_leg counts every vertex, floor.legs_min_leg these).
  const legBones = new Set();
  for (const p of map.pairs) {
    if (!/^(Left|Right)(UpperLeg|LowerLeg|Foot|Toes)$/.test(p.role ?? '')) continue;
    const node = findTarget(p.target_name);
    if (node) node.traverse((o) => legBones.add(o));
  }
  // Also remembers the bone weighted most on the lowest vertex (lowestBone). With `legs`
  // only vertices weighted most to a leg bone count.
  let lowestBone = null;
  const lowestVertex = (legs = false) => {
    let lowest = Infinity;
    const v = new THREE.Vector3();
    for (const mesh of skinned) {
      const count = mesh.geometry.attributes.position.count;
      const step = Math.max(1, Math.floor(count / 4000));
      const index = mesh.geometry.attributes.skinIndex, weight = mesh.geometry.attributes.skinWeight;
      for (let i = 0; i < count; i += step) {
        let bone = null, best = -1;
        for (let k = 0; k < 4 && index && weight; ++k) {
          if (weight.getComponent(i, k) > best) best = weight.getComponent(i, k), bone = mesh.skeleton.bones[index.getComponent(i, k)];
        }
        if (legs && !legBones.has(bone)) continue;
        mesh.getVertexPosition(i, v);
        v.applyMatrix4(mesh.matrixWorld);
        if (v.y < lowest) lowest = v.y, lowestBone = bone;
      }
    }
    return lowest;
  };
  scene.updateMatrixWorld(true);
  const restFloor = skinned.length ? lowestVertex() : NaN;
  const hipsPair = map.pairs.find((p) => p.role === 'Hips');
  const hips = hipsPair ? findTarget(hipsPair.target_name) : null;
  const restHips = hips ? hips.getWorldPosition(new THREE.Vector3()).y : NaN;
  const leg = restHips - restFloor;
  // A segment whose two target nodes sit at one point at rest (a thumb hanging from the
  // forearm at the wrist, beside the hand) has no direction: listed as skipped, not scored.
  let size = 0;
  const p0 = new THREE.Vector3(), p1 = new THREE.Vector3();
  for (const s of segments) {
    findTarget(s.to.target_name).getWorldPosition(p1).sub(findTarget(s.from.target_name).getWorldPosition(p0));
    s.restLength = p1.length();
    size = Math.max(size, s.restLength);
  }
  for (const s of segments) {
    if (!(s.restLength > 1e-4 * size)) s.skip = 'the two target nodes sit at one point at rest: no direction';
    // From the source's root (Bandai's dummy joint_Root at the origin) to the hips is the
    // root motion's vector, and --floor lifts one end of it: not a limb.
    const from = sourceBone.get(s.from.source_name);
    if (!(from.parent && from.parent.isBone)) s.skip = 'starts at the source root: the root-to-hips vector is root motion';
  }
  targetMixer.clipAction(clip).play();

  const duration = Math.min(bvh.clip.duration, clip.duration);
  const samples = Math.max(2, args.samples);
  const upright = [];
  const floors = [];
  let worstFloor = null, worstLegFloor = null;
  const legFloors = [];
  // The source's own figure: its lowest bone (End Sites included) under its Hips against
  // the floor it usually stands on (the median of those per-time lowest points: its zero
  // pose need not stand), in its legs (the median Hips height above the lowest point).
  const sourceHips = hipsPair ? sourceBone.get(hipsPair.source_name) : null;
  const sourceLowest = [], sourceHipsHeight = [];
  const median = (v) => [...v].sort((x, y) => x - y)[Math.floor(v.length / 2)];
  const a = new THREE.Vector3(), b = new THREE.Vector3(), c = new THREE.Vector3(), d = new THREE.Vector3();
  for (let k = 0; k < samples; ++k) {
    const t = (duration * k) / (samples - 1) * 0.999;
    sourceMixer.setTime(t);
    targetMixer.setTime(t);
    sourceRoot.updateMatrixWorld(true);
    scene.updateMatrixWorld(true);
    for (const s of segments) {
      if (s.skip) continue;
      sourceBone.get(s.to.source_name).getWorldPosition(b).sub(sourceBone.get(s.from.source_name).getWorldPosition(a));
      findTarget(s.to.target_name).getWorldPosition(d).sub(findTarget(s.from.target_name).getWorldPosition(c));
      if (b.lengthSq() > 0 && d.lengthSq() > 0) s.angles.push(THREE.MathUtils.radToDeg(b.angleTo(d)));
    }
    if (args.upright) {
      const [from, to] = args.upright.map((role) => {
        const pair = map.pairs.find((p) => p.role === role);
        return pair ? findTarget(pair.target_name) : undefined;
      });
      if (!from || !to) throw new Error(`--upright ${args.upright.join(':')}: the map has no such roles`);
      to.getWorldPosition(b).sub(from.getWorldPosition(a));
      upright.push(THREE.MathUtils.radToDeg(b.angleTo(new THREE.Vector3(0, 1, 0))));
    }
    if (sourceHips) {
      let low = Infinity;
      sourceHips.traverse((o) => { if (o.isBone) low = Math.min(low, o.getWorldPosition(a).y); });
      sourceLowest.push(low);
      sourceHipsHeight.push(sourceHips.getWorldPosition(a).y);
    }
    if (skinned.length && leg > 0) {
      floors.push((lowestVertex() - restFloor) / leg);
      if (floors[floors.length - 1] <= Math.min(...floors)) worstFloor = { time: t, node: lowestBone ? lowestBone.name : null };
      if (legBones.size) {
        legFloors.push((lowestVertex(true) - restFloor) / leg);
        if (legFloors[legFloors.length - 1] <= Math.min(...legFloors)) worstLegFloor = { time: t, node: lowestBone ? lowestBone.name : null };
      }
    }
  }
  const out = { times: samples, pairs: [], skipped: [] };
  let sum = 0;
  for (const s of segments) {
    if (s.skip) {
      out.skipped.push({ target: `${s.from.target_name}->${s.to.target_name}`, why: s.skip });
      continue;
    }
    if (!s.angles.length) continue;
    const st = stats(s.angles);
    out.pairs.push({ source: `${s.from.source_name}->${s.to.source_name}`, target: `${s.from.target_name}->${s.to.target_name}`, ...st });
    sum += st.mean;
  }
  out.mean = out.pairs.length ? sum / out.pairs.length : null;
  // Issue 13's goal is per clip x rig pair: mean and p95 over every sample of every
  // measured segment of the run together ("pairs" above are per segment). Absent when
  // no segment was measured.
  const pooled = segments.filter((s) => !s.skip).flatMap((s) => s.angles);
  if (pooled.length) out.pair = { ...stats(pooled), samples: pooled.length };
  if (upright.length) out.upright = stats(upright);
  if (floors.length) {
    out.floor = { min_leg: Math.min(...floors), mean_leg: floors.reduce((a, v) => a + v, 0) / floors.length,
                  rest_floor: restFloor, leg, worst_time: worstFloor.time, worst_node: worstFloor.node };
    if (sourceLowest.length) {
      const floor = median(sourceLowest), sourceLeg = median(sourceHipsHeight.map((h, i) => h - sourceLowest[i]));
      if (sourceLeg > 0) out.floor.source_min_leg = (Math.min(...sourceLowest) - floor) / sourceLeg;
    }
    if (legFloors.length) {
      Object.assign(out.floor, { legs_min_leg: Math.min(...legFloors), legs_worst_time: worstLegFloor.time,
                                 legs_worst_node: worstLegFloor.node });
    }
  }
  process.stdout.write(JSON.stringify(out) + '\n');
}

main().catch((e) => {
  process.stderr.write(`three_check: ${e && e.message ? e.message : e}\n`);
  process.exit(2);
});
