// window.renderGlb(url, width, height, time) → a PNG data URL of the glb rendered by three.js
// from its first camera (the scene's), at width × height, with every animation (including
// KHR_animation_pointer, through @needle-tools/three-animation-pointer) at `time` seconds.
// Colour as three.js does by default: sRGB base colour textures decoded, sRGB output; no
// antialiasing; cleared to transparent black.
import * as THREE from "three";
import { GLTFLoader } from "three/addons/loaders/GLTFLoader.js";
import { GLTFAnimationPointerExtension } from "@needle-tools/three-animation-pointer";

window.renderGlb = async (url, width, height, time) => {
  const loader = new GLTFLoader();
  loader.register((parser) => new GLTFAnimationPointerExtension(parser));
  const gltf = await loader.loadAsync(url);
  const camera = gltf.cameras[0];
  if (!camera) throw new Error("the glb has no camera");
  const renderer = new THREE.WebGLRenderer({ antialias: false, alpha: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(1);
  renderer.setSize(width, height, false);
  renderer.setClearColor(0x000000, 0);
  document.body.replaceChildren(renderer.domElement);
  const mixer = new THREE.AnimationMixer(gltf.scene);
  for (const clip of gltf.animations) {
    const action = mixer.clipAction(clip);
    action.setLoop(THREE.LoopOnce, 1); // the last key is held, not wrapped back to the first
    action.clampWhenFinished = true;
    action.play();
  }
  mixer.setTime(time);
  gltf.scene.updateMatrixWorld(true);
  renderer.render(gltf.scene, camera);
  const png = renderer.domElement.toDataURL("image/png");
  renderer.dispose();
  return png;
};
window.harnessReady = true;
