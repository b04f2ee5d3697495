// Checks an animated Sylva .glb: the Khronos glTF-Validator reports no error
// and no warning, and three.js's AnimationMixer (with its meshopt decoder),
// at the sampled frames given in EXPECTED.json, puts every bone (joint =
// skeleton node, at its branch's p0; or a bone of merged nodes, named after
// its root node) and the listed skinned vertices where the simulation (or
// the rig) put them.
//
// Usage: node animated.mjs FILE.glb EXPECTED.json
// EXPECTED.json: { "tolerance": 1e-4, "frames": [ { "time": t,
//   "joints": [[x, y, z], ...] by node id, or { "node_N": [x, y, z], ... },
//   "vertices": { "bark": [[index, x, y, z], ...], "leaves": [...] } } ] }
// Prints one JSON line with the figures; exits 1 on any failure.

import { readFileSync } from "node:fs";
import validator from "gltf-validator";
import * as THREE from "three";
import { GLTFLoader } from "three/addons/loaders/GLTFLoader.js";
import { MeshoptDecoder } from "three/examples/jsm/libs/meshopt_decoder.module.js";

const [file, expectedFile] = process.argv.slice(2);
if (!file || !expectedFile) {
  console.error("usage: node animated.mjs FILE.glb EXPECTED.json");
  process.exit(2);
}
const bytes = readFileSync(file);
const expected = JSON.parse(readFileSync(expectedFile, "utf8"));
const failures = [];

// 1. The validator.
const report = await validator.validateBytes(new Uint8Array(bytes), { maxIssues: 100 });
const { numErrors, numWarnings } = report.issues;
if (numErrors > 0 || numWarnings > 0) {
  const worst = report.issues.messages.filter((m) => m.severity <= 1).slice(0, 10);
  failures.push(`validator: ${numErrors} errors, ${numWarnings} warnings: ${JSON.stringify(worst)}`);
}

// 2. three.js.
const ab = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
await MeshoptDecoder.ready;
const loader = new GLTFLoader().setMeshoptDecoder(MeshoptDecoder);
const gltf = await new Promise((resolve, reject) => loader.parse(ab, "", resolve, reject));
const clip = gltf.animations[0];
if (!clip) failures.push("no animation clip");
// [name, position] of each expected joint in a frame.
const named = (joints) =>
  Array.isArray(joints) ? joints.map((p, i) => [`node_${i}`, p]) : Object.entries(joints);
const bones = [];
for (const [name] of named(expected.frames[0].joints)) {
  const b = gltf.scene.getObjectByName(name);
  if (!b || !b.isBone) {
    failures.push(`${name} is not a bone`);
    break;
  }
  bones.push(b);
}
const skinned = {};
gltf.scene.traverse((o) => {
  if (o.isSkinnedMesh) skinned[o.name] = o;
});
if (!skinned.bark) failures.push("no skinned mesh named bark");

const mixer = new THREE.AnimationMixer(gltf.scene);
if (clip) {
  // Play once and hold the last frame, so the clip's end can be sampled too.
  const action = mixer.clipAction(clip);
  action.setLoop(THREE.LoopOnce);
  action.clampWhenFinished = true;
  action.play();
}
const tol = expected.tolerance ?? 1e-4;
let worstJoint = 0;
let worstVertex = 0;
const v = new THREE.Vector3();
for (const frame of expected.frames) {
  if (failures.length) break;
  mixer.setTime(frame.time);
  gltf.scene.updateMatrixWorld(true);
  named(frame.joints).forEach(([name, want], i) => {
    bones[i].getWorldPosition(v);
    const d = Math.hypot(v.x - want[0], v.y - want[1], v.z - want[2]);
    worstJoint = Math.max(worstJoint, d);
    if (!(d <= tol) && failures.length < 10) {
      failures.push(`t=${frame.time} ${name}: three.js ${v.toArray()} vs expected ${want}`);
    }
  });
  for (const [name, list] of Object.entries(frame.vertices ?? {})) {
    const mesh = skinned[name];
    if (!mesh) {
      failures.push(`no skinned mesh named ${name}`);
      continue;
    }
    for (const [index, x, y, z] of list) {
      mesh.getVertexPosition(index, v);
      v.applyMatrix4(mesh.matrixWorld);
      const d = Math.hypot(v.x - x, v.y - y, v.z - z);
      worstVertex = Math.max(worstVertex, d);
      if (!(d <= tol) && failures.length < 10) {
        failures.push(`t=${frame.time} ${name} vertex ${index}: three.js ${v.toArray()} vs deform ${[x, y, z]}`);
      }
    }
  }
}
console.log(
  JSON.stringify({
    errors: numErrors,
    warnings: numWarnings,
    infos: report.issues.numInfos,
    bones: bones.length,
    frames: expected.frames.length,
    clip_duration: clip?.duration,
    tracks: clip?.tracks.length,
    worst_joint_distance: worstJoint,
    worst_vertex_distance: worstVertex,
    failures,
  }),
);
process.exit(failures.length ? 1 : 0);
