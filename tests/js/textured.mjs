// Checks a textured Sylva .glb: runs the Khronos glTF-Validator and loads the
// file with three.js's GLTFLoader under Node, then prints what both saw as
// one JSON line (the Rust tests assert on it):
//   {file, validator: {errors, warnings, infos, hints, messages},
//    meshes: [{name, skinned, uv, tangent, material: {type, map, normalMap,
//              alphaTest, transparent, side, roughness, metalness}}],
//    images: [{width, height, colorType}], animations: [{name, duration}]}
// Node has no image decoder, so GLTFLoader would leave every texture slot
// empty without an error: the parser's image loading is replaced by a
// stand-in that reads the PNG header from the image's buffer view (refusing
// bytes that are not a PNG) and returns a texture of that size.
//
// Usage: node textured.mjs FILE.glb   (exits 1 when the file cannot be loaded)

import { readFileSync } from "node:fs";
import validator from "gltf-validator";
import * as THREE from "three";
import { GLTFLoader } from "three/addons/loaders/GLTFLoader.js";

const file = process.argv[2];
if (!file) {
  console.error("usage: node textured.mjs FILE.glb");
  process.exit(2);
}
const bytes = readFileSync(file);

const report = await validator.validateBytes(new Uint8Array(bytes), { maxIssues: 0 });
const issues = report.issues;
const severity = ["error", "warning", "info", "hint"];
const validatorSeen = {
  errors: issues.numErrors,
  warnings: issues.numWarnings,
  infos: issues.numInfos,
  hints: issues.numHints,
  messages: issues.messages
    .slice(0, 20)
    .map((m) => `${severity[m.severity]} ${m.code} ${m.pointer ?? ""}: ${m.message}`),
};

const PNG_SIGNATURE = [0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a];
const images = [];

// The stand-in for GLTFLoader's image decoding: a texture whose image is
// the PNG's size, read from its IHDR chunk.
function stubImages(parser) {
  parser.loadImageSource = async (sourceIndex) => {
    const def = parser.json.images[sourceIndex];
    if (def.bufferView === undefined) throw new Error(`image ${sourceIndex} has no bufferView`);
    const view = new Uint8Array(await parser.getDependency("bufferView", def.bufferView));
    if (def.mimeType !== "image/png" || PNG_SIGNATURE.some((b, i) => view[i] !== b)) {
      throw new Error(`image ${sourceIndex} is not a PNG (${def.mimeType})`);
    }
    const dv = new DataView(view.buffer, view.byteOffset, view.byteLength);
    const image = { width: dv.getUint32(16), height: dv.getUint32(20), data: view };
    images[sourceIndex] = { width: image.width, height: image.height, colorType: view[25] };
    const texture = new THREE.Texture(image);
    texture.userData.mimeType = def.mimeType;
    return texture;
  };
  return { name: "sylva_stub_images" };
}

const loader = new GLTFLoader();
loader.register(stubImages);
const ab = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
let gltf;
try {
  gltf = await new Promise((resolve, reject) => loader.parse(ab, "", resolve, reject));
} catch (e) {
  console.log(JSON.stringify({ file, validator: validatorSeen, error: String(e) }));
  process.exit(1);
}

const slot = (t) =>
  t
    ? {
        width: t.image.width,
        height: t.image.height,
        wrapS: t.wrapS === THREE.RepeatWrapping ? "repeat" : t.wrapS === THREE.ClampToEdgeWrapping ? "clamp" : "other",
        wrapT: t.wrapT === THREE.RepeatWrapping ? "repeat" : t.wrapT === THREE.ClampToEdgeWrapping ? "clamp" : "other",
        mipmaps: t.generateMipmaps && t.minFilter === THREE.LinearMipmapLinearFilter,
        srgb: t.colorSpace === THREE.SRGBColorSpace,
      }
    : null;
const meshes = [];
gltf.scene.traverse((o) => {
  if (!o.isMesh) return;
  const m = o.material;
  meshes.push({
    name: o.name,
    skinned: !!o.isSkinnedMesh,
    uv: !!o.geometry.attributes.uv,
    tangent: !!o.geometry.attributes.tangent,
    material: {
      type: m.type,
      map: slot(m.map),
      normalMap: slot(m.normalMap),
      alphaTest: m.alphaTest,
      transparent: m.transparent,
      side: m.side === THREE.DoubleSide ? "double" : m.side === THREE.FrontSide ? "front" : "back",
      roughness: m.roughness,
      metalness: m.metalness,
    },
  });
});
const animations = gltf.animations.map((a) => ({ name: a.name, duration: a.duration }));
console.log(JSON.stringify({ file, validator: validatorSeen, meshes, images, animations }));
