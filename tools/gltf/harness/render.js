// window.renderGlb(url, width, height, time) → a PNG data URL of the glb rendered by three.js
// from its first camera (the scene's), at width × height, with every animation (including
// KHR_animation_pointer, through @needle-tools/three-animation-pointer) at `time` seconds.
// Colour as three.js does by default: sRGB base colour textures decoded, sRGB output; no
// antialiasing; cleared to transparent black.
//
// Two gaps of three.js 0.187 + the plugin 1.0.7 are filled here, as a conforming viewer does:
// the plugin has no path for KHR_texture_transform's `rotation` (added below: map.rotation),
// and three.js composes a texture matrix as T·S·R where glTF says T·R·S — GLTFLoader fixes
// that once at load (three.js #34032) and freezes the matrix, so an animated transform would
// not move; after each update the matrix is recomputed here with GLTFLoader's own formula.
import * as THREE from "three";
import { GLTFLoader } from "three/addons/loaders/GLTFLoader.js";
import { GLTFAnimationPointerExtension } from "@needle-tools/three-animation-pointer";

let renderer = null;

window.renderGlb = async (url, width, height, time) => {
  const loader = new GLTFLoader();
  loader.register((parser) => {
    const pointer = new GLTFAnimationPointerExtension(parser);
    pointer.setAnimationPointerResolver({
      resolvePath: (path) => path.replace(
        /^(\/materials\/\d+\/)pbrMetallicRoughness\/baseColorTexture\/extensions\/KHR_texture_transform\/rotation$/,
        "$1map/rotation",
      ),
    });
    return pointer;
  });
  const gltf = await loader.loadAsync(url);
  const camera = gltf.cameras[0];
  if (!camera) throw new Error("the glb has no camera");
  // one renderer for every call: a page may hold only so many WebGL contexts
  renderer ??= new THREE.WebGLRenderer({ antialias: false, alpha: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(1);
  renderer.setSize(width, height, false);
  renderer.setClearColor(0x000000, 0);
  if (renderer.domElement.parentNode !== document.body) document.body.replaceChildren(renderer.domElement);
  const mixer = new THREE.AnimationMixer(gltf.scene);
  for (const clip of gltf.animations) {
    const action = mixer.clipAction(clip);
    action.setLoop(THREE.LoopOnce, 1); // the last key is held, not wrapped back to the first
    action.clampWhenFinished = true;
    action.play();
  }
  mixer.setTime(time);
  gltf.scene.traverse((object) => {
    const map = object.material && object.material.map;
    if (map && gltf.animations.length) gltfTextureMatrix(map);
  });
  gltf.scene.updateMatrixWorld(true);
  renderer.render(gltf.scene, camera);
  const png = renderer.domElement.toDataURL("image/png");
  gltf.scene.traverse((object) => {  // free this glb's GPU objects; the renderer stays
    if (object.geometry) object.geometry.dispose();
    if (object.material) {
      if (object.material.map) object.material.map.dispose();
      object.material.dispose();
    }
  });
  return png;
};
// glTF's T · R · S of a texture's offset, rotation and repeat (GLTFLoader's KHR_texture_transform)
function gltfTextureMatrix(texture) {
  const c = Math.cos(texture.rotation);
  const s = Math.sin(texture.rotation);
  const { x: sx, y: sy } = texture.repeat;
  texture.matrix.set(sx * c, sy * s, texture.offset.x, -sx * s, sy * c, texture.offset.y, 0, 0, 1);
  texture.matrixAutoUpdate = false;
}

window.harnessReady = true;
