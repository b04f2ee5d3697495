// Loads a .glb with three.js's GLTFLoader under Node and prints what it sees.
// Usage: node bounds.mjs FILE.glb
// Prints one JSON line: {file, meshes: [{name, vertices, triangles, doubleSided, color}], min, max}
import { readFile } from 'node:fs/promises';
import * as THREE from 'three';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';

const file = process.argv[2];
if (!file) {
  console.error('usage: node bounds.mjs FILE.glb');
  process.exit(2);
}
const data = await readFile(file);
const buffer = data.buffer.slice(data.byteOffset, data.byteOffset + data.byteLength);
const gltf = await new Promise((resolve, reject) => new GLTFLoader().parse(buffer, '', resolve, reject));
gltf.scene.updateMatrixWorld(true);
const meshes = [];
gltf.scene.traverse((o) => {
  if (o.isMesh) {
    const g = o.geometry;
    meshes.push({
      name: o.name,
      vertices: g.attributes.position.count,
      triangles: g.index ? g.index.count / 3 : g.attributes.position.count / 3,
      hasNormals: !!g.attributes.normal,
      doubleSided: o.material.side === THREE.DoubleSide,
      color: o.material.color.getHexString(THREE.SRGBColorSpace),
    });
  }
});
const box = new THREE.Box3().setFromObject(gltf.scene);
console.log(JSON.stringify({ file, meshes, min: box.min.toArray(), max: box.max.toArray() }));
