// Checks a compressed Sylva .glb against the plain one of the same tree:
// the Khronos glTF-Validator reports no error and no warning on the
// compressed file, three.js's GLTFLoader (with its meshopt decoder) loads
// both, and every mesh's decoded vertices (positions in the scene's frame,
// unit normals, uvs after the KHR_texture_transform that three.js puts on
// the material's textures) equal the plain file's within the given
// tolerances. Node has no image decoder: images load as empty textures
// (the geometry is what is compared).
//
// Usage: node compressed.mjs PLAIN.glb COMPRESSED.glb POSITION_TOL [UNIT_TOL] [UV_TOL]
// Prints one JSON line with the figures; exits 1 on any failure.

import { readFileSync } from "node:fs";
import validator from "gltf-validator";
import * as THREE from "three";
import { GLTFLoader } from "three/addons/loaders/GLTFLoader.js";
import { MeshoptDecoder } from "three/examples/jsm/libs/meshopt_decoder.module.js";

const [plainFile, packedFile, posTolArg, unitTolArg, uvTolArg] = process.argv.slice(2);
if (!plainFile || !packedFile || !posTolArg) {
  console.error("usage: node compressed.mjs PLAIN.glb COMPRESSED.glb POSITION_TOL [UNIT_TOL] [UV_TOL]");
  process.exit(2);
}
const posTol = Number(posTolArg);
const unitTol = Number(unitTolArg ?? 0.02);
const uvTol = Number(uvTolArg ?? 1e-3);
const failures = [];

const packedBytes = readFileSync(packedFile);
const report = await validator.validateBytes(new Uint8Array(packedBytes), { maxIssues: 100 });
const { numErrors, numWarnings } = report.issues;
if (numErrors > 0 || numWarnings > 0) {
  const worst = report.issues.messages.filter((m) => m.severity <= 1).slice(0, 10);
  failures.push(`validator: ${numErrors} errors, ${numWarnings} warnings: ${JSON.stringify(worst)}`);
}

await MeshoptDecoder.ready;
// Images as empty textures, undecoded.
function emptyImages(parser) {
  parser.loadImageSource = async () => new THREE.Texture({ width: 1, height: 1 });
  return { name: "sylva_empty_images" };
}

async function load(bytes) {
  const ab = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
  const loader = new GLTFLoader().setMeshoptDecoder(MeshoptDecoder);
  loader.register(emptyImages);
  const gltf = await new Promise((resolve, reject) => loader.parse(ab, "", resolve, reject));
  gltf.scene.updateMatrixWorld(true);
  const meshes = {};
  gltf.scene.traverse((o) => {
    if (o.isMesh) meshes[o.name] = o;
  });
  return { gltf, meshes };
}

// The uv transform three.js applies to a mesh's base colour texture (from
// KHR_texture_transform); its normal map must have the same.
function uvTransform(mesh) {
  const map = mesh.material.map;
  if (!map) return { offset: [0, 0], scale: [1, 1] };
  const n = mesh.material.normalMap;
  if (n && !(n.offset.equals(map.offset) && n.repeat.equals(map.repeat))) {
    failures.push(`${mesh.name}: the normal map's uv transform differs from the base colour's`);
  }
  return { offset: map.offset.toArray(), scale: map.repeat.toArray() };
}

const plain = await load(readFileSync(plainFile));
const packed = await load(packedBytes);
const figures = { meshes: {}, extensionsRequired: packed.gltf.parser.json.extensionsRequired ?? [] };
const p = new THREE.Vector3();
const q = new THREE.Vector3();
for (const [name, a] of Object.entries(plain.meshes)) {
  const b = packed.meshes[name];
  if (!b) {
    failures.push(`no mesh ${name} in the compressed file`);
    continue;
  }
  const n = a.geometry.attributes.position.count;
  if (b.geometry.attributes.position.count !== n) {
    failures.push(`${name}: ${b.geometry.attributes.position.count} vertices, plain has ${n}`);
    continue;
  }
  const ia = a.geometry.index;
  const ib = b.geometry.index;
  // Triangles in order, each as its rotation that starts at its smallest
  // index (meshopt's index codec may rotate a triangle; winding is kept).
  const canonical = (idx, t) => {
    const v = [idx.getX(3 * t), idx.getX(3 * t + 1), idx.getX(3 * t + 2)];
    const k = v.indexOf(Math.min(...v));
    return `${v[k]},${v[(k + 1) % 3]},${v[(k + 2) % 3]}`;
  };
  let triangleMismatch = 0;
  if (ia && ib) {
    if (ia.count !== ib.count) failures.push(`${name}: ${ib.count} indices, plain has ${ia.count}`);
    else
      for (let t = 0; t < ia.count / 3; t++) if (canonical(ia, t) !== canonical(ib, t)) triangleMismatch++;
  } else if (!!ia !== !!ib) failures.push(`${name}: indices in one file only`);
  if (triangleMismatch) failures.push(`${name}: ${triangleMismatch} triangles differ`);
  let worstPos = 0;
  let worstNormal = 0;
  let worstUv = 0;
  const na = a.geometry.attributes.normal;
  const nb = b.geometry.attributes.normal;
  const ua = a.geometry.attributes.uv;
  const ub = b.geometry.attributes.uv;
  const tb = uvTransform(b);
  for (let i = 0; i < n; i++) {
    a.getVertexPosition(i, p).applyMatrix4(a.matrixWorld);
    b.getVertexPosition(i, q).applyMatrix4(b.matrixWorld);
    worstPos = Math.max(worstPos, p.distanceTo(q));
    if (na && nb) {
      p.fromBufferAttribute(na, i).normalize();
      q.fromBufferAttribute(nb, i).normalize();
      worstNormal = Math.max(worstNormal, p.distanceTo(q));
    }
    if (ua && ub) {
      const u = tb.offset[0] + tb.scale[0] * ub.getX(i);
      const v = tb.offset[1] + tb.scale[1] * ub.getY(i);
      worstUv = Math.max(worstUv, Math.hypot(u - ua.getX(i), v - ua.getY(i)));
    }
  }
  if (!!na !== !!nb) failures.push(`${name}: normals in one file only`);
  if (!!ua !== !!ub) failures.push(`${name}: uvs in one file only`);
  if (!(worstPos <= posTol)) failures.push(`${name}: position off by ${worstPos} > ${posTol}`);
  if (!(worstNormal <= unitTol)) failures.push(`${name}: normal off by ${worstNormal} > ${unitTol}`);
  if (!(worstUv <= uvTol)) failures.push(`${name}: uv off by ${worstUv} > ${uvTol}`);
  figures.meshes[name] = { vertices: n, worstPos, worstNormal, worstUv };
}
for (const name of Object.keys(packed.meshes)) {
  if (!plain.meshes[name]) failures.push(`mesh ${name} only in the compressed file`);
}
console.log(
  JSON.stringify({
    errors: numErrors,
    warnings: numWarnings,
    infos: report.issues.numInfos,
    ...figures,
    failures,
  }),
);
process.exit(failures.length ? 1 : 0);
