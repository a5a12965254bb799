// The 3D view: the surface of the current choices, translucent (as in the paper's figures),
// coloured by connected component, with orbit controls; the current interspace's slab is
// outlined. Renders on demand (after a change or a camera move).

import * as THREE from "three";
import { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";
import { bounds, type Mesh } from "./mesh";
import { colourRGB } from "./model";

export class View3D {
  private renderer: THREE.WebGLRenderer;
  private scene = new THREE.Scene();
  private camera: THREE.PerspectiveCamera;
  private controls: OrbitControls;
  private surface: THREE.Mesh | null = null;
  private slab: THREE.LineSegments | null = null;
  private framed = false;
  private pending = false;
  /** Called after each rendered frame (the page records its timings there). */
  onFrame: (() => void) | null = null;

  constructor(private host: HTMLElement) {
    this.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(window.devicePixelRatio || 1);
    this.renderer.setClearColor(0xf7f7f7);
    host.appendChild(this.renderer.domElement);
    this.camera = new THREE.PerspectiveCamera(35, 1, 0.1, 1e5);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.addEventListener("change", () => this.requestRender());
    this.scene.add(new THREE.AmbientLight(0xffffff, 0.55));
    const key = new THREE.DirectionalLight(0xffffff, 0.9);
    key.position.set(1, 1.5, 2);
    this.camera.add(key);
    this.scene.add(this.camera);
    new ResizeObserver(() => this.resize()).observe(host);
    this.resize();
  }

  private resize(): void {
    const w = this.host.clientWidth || 400;
    const h = this.host.clientHeight || 300;
    this.renderer.setSize(w, h, false);
    this.renderer.domElement.style.width = `${w}px`;
    this.renderer.domElement.style.height = `${h}px`;
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.requestRender();
  }

  requestRender(): void {
    if (this.pending) return;
    this.pending = true;
    requestAnimationFrame(() => {
      this.pending = false;
      this.renderer.render(this.scene, this.camera);
      if (this.onFrame) this.onFrame();
    });
  }

  setMesh(mesh: Mesh): void {
    const g = new THREE.BufferGeometry();
    g.setAttribute("position", new THREE.BufferAttribute(mesh.positions, 3));
    g.setIndex(new THREE.BufferAttribute(mesh.indices, 1));
    const col = new Float32Array(mesh.positions.length);
    for (let k = 0; k < mesh.components.length; k++) {
      const [r, gg, b] = colourRGB(mesh.components[k]);
      col[3 * k] = r; col[3 * k + 1] = gg; col[3 * k + 2] = b;
    }
    g.setAttribute("color", new THREE.BufferAttribute(col, 3));
    g.computeVertexNormals();
    if (this.surface) {
      this.scene.remove(this.surface);
      this.surface.geometry.dispose();
      (this.surface.material as THREE.Material).dispose();
    }
    const mat = new THREE.MeshPhongMaterial({
      vertexColors: true, transparent: true, opacity: 0.55, side: THREE.DoubleSide, depthWrite: false, shininess: 30,
    });
    this.surface = new THREE.Mesh(g, mat);
    this.scene.add(this.surface);
    if (!this.framed && mesh.positions.length) {
      const [lo, hi] = bounds(mesh.positions);
      const c = new THREE.Vector3((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2);
      const r = Math.max(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]) || 1;
      this.camera.up.set(0, 0, 1);
      this.camera.position.set(c.x + 1.2 * r, c.y - 1.9 * r, c.z + 0.8 * r);
      this.camera.near = r / 100;
      this.camera.far = r * 100;
      this.camera.updateProjectionMatrix();
      this.controls.target.copy(c);
      this.controls.update();
      this.framed = true;
    }
    this.requestRender();
  }

  /** Outline the slab between planes z0 and z1 (skipped when `show` is false: planes that are
   * not axial have no z slab in patient coordinates). */
  setSlab(z0: number, z1: number, show: boolean): void {
    if (this.slab) {
      this.scene.remove(this.slab);
      this.slab.geometry.dispose();
      this.slab = null;
    }
    if (!show || !this.surface) {
      this.requestRender();
      return;
    }
    const pos = this.surface.geometry.getAttribute("position").array as Float32Array;
    const [lo, hi] = bounds(pos);
    const box = new THREE.Box3(new THREE.Vector3(lo[0], lo[1], z0), new THREE.Vector3(hi[0], hi[1], z1));
    const helper = new THREE.Box3Helper(box, new THREE.Color(0x222222));
    this.slab = helper;
    this.scene.add(helper);
    this.requestRender();
  }
}
