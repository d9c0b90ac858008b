// The 3D view in the table frame (CONTRACTS.md): metres, origin at the centre of the playing
// surface, +x towards the robot's end, +y to the player's left, +z up. Table with lines and net,
// the racket (red and black blade, handle) following its pose, the ball with a fading trail, the
// predicted path and bounce, the hitting-plane crossing, and one frustum per camera.
import * as THREE from "three";
import { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";

export const TABLE_LENGTH_M = 2.74;
export const TABLE_WIDTH_M = 1.525;
export const NET_HEIGHT_M = 0.1525;
export const BALL_RADIUS_M = 0.02;
export const BLADE_ACROSS_M = 0.075;  // semi-axis across the blade (racket y)
export const BLADE_ALONG_M = 0.09;    // semi-axis along the handle (racket x)
const TRAIL_POINTS = 90;

export interface Vec3Like { x: number; y: number; z: number }

export interface RigCamera {
  name: string;
  role: string;
  image_width: number;
  image_height: number;
  camera_matrix: number[];
  rotation_cam_from_table: number[];
  centre_in_table: number[];
}

export interface RacketView {
  position: Vec3Like;
  normal: Vec3Like;
  orientation?: { w: number; x: number; y: number; z: number };
  measured: boolean;
}

export class TableScene {
  readonly renderer: THREE.WebGLRenderer;
  private readonly scene = new THREE.Scene();
  private readonly camera = new THREE.PerspectiveCamera(45, 1, 0.01, 50);
  private readonly controls: OrbitControls;
  private readonly ball: THREE.Mesh;
  private readonly trail: THREE.Line;
  private readonly trailPositions = new Float32Array(TRAIL_POINTS * 3);
  private readonly trailColors = new Float32Array(TRAIL_POINTS * 3);
  private trailCount = 0;
  private readonly path: THREE.Line;
  private readonly bounce: THREE.Mesh;
  // Measured bounces (/bounce, e.g. one camera's monocular estimates): the last few, each a
  // disc of its 1-sigma ellipse.
  private readonly measuredBounces: THREE.Mesh[] = [];
  private readonly crossing: THREE.Mesh;
  private readonly racket = new THREE.Group();
  private readonly racketMaterials: THREE.MeshStandardMaterial[] = [];
  private readonly normalArrow: THREE.ArrowHelper;
  private readonly frustums = new THREE.Group();
  private lastBallMs = 0;

  constructor(private readonly host: HTMLElement) {
    this.renderer = new THREE.WebGLRenderer({ antialias: true });
    this.renderer.setPixelRatio(Math.min(window.devicePixelRatio, 2));
    this.renderer.setClearColor(0x10151c);
    host.appendChild(this.renderer.domElement);

    this.camera.up.set(0, 0, 1);
    this.camera.position.set(-3.7, -2.3, 2.2);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.target.set(0.1, 0, 0);
    this.controls.enableDamping = true;
    this.controls.update();

    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x334455, 1.6));
    const sun = new THREE.DirectionalLight(0xffffff, 1.6);
    sun.position.set(-1, -2, 4);
    this.scene.add(sun);

    this.addTable();

    this.ball = new THREE.Mesh(
      new THREE.SphereGeometry(BALL_RADIUS_M, 24, 16),
      new THREE.MeshStandardMaterial({ color: 0xff9a1f, emissive: 0x803c00, roughness: 0.5 }),
    );
    this.ball.visible = false;
    this.scene.add(this.ball);

    const trailGeometry = new THREE.BufferGeometry();
    trailGeometry.setAttribute("position", new THREE.BufferAttribute(this.trailPositions, 3));
    trailGeometry.setAttribute("color", new THREE.BufferAttribute(this.trailColors, 3));
    this.trail = new THREE.Line(trailGeometry, new THREE.LineBasicMaterial({ vertexColors: true }));
    this.trail.frustumCulled = false;
    this.scene.add(this.trail);

    const pathGeometry = new THREE.BufferGeometry();
    pathGeometry.setAttribute("position", new THREE.BufferAttribute(new Float32Array(3 * 512), 3));
    this.path = new THREE.Line(
      pathGeometry,
      new THREE.LineDashedMaterial({ color: 0x6fe3ff, dashSize: 0.04, gapSize: 0.025 }),
    );
    this.path.frustumCulled = false;
    this.path.visible = false;
    this.scene.add(this.path);

    this.bounce = new THREE.Mesh(
      new THREE.RingGeometry(0.03, 0.05, 32),
      new THREE.MeshBasicMaterial({ color: 0x6fe3ff, side: THREE.DoubleSide }),
    );
    this.bounce.position.z = 0.002;
    this.bounce.visible = false;
    this.scene.add(this.bounce);

    this.crossing = new THREE.Mesh(
      new THREE.OctahedronGeometry(0.03),
      new THREE.MeshBasicMaterial({ color: 0xffe14d, wireframe: true }),
    );
    this.crossing.visible = false;
    this.scene.add(this.crossing);

    this.addRacket();
    this.normalArrow = new THREE.ArrowHelper(new THREE.Vector3(0, 0, 1), new THREE.Vector3(), 0.18, 0xff5a5a, 0.04, 0.025);
    this.racket.add(this.normalArrow);
    this.racket.visible = false;
    this.scene.add(this.racket);
    this.scene.add(this.frustums);

    new ResizeObserver(() => this.resize()).observe(host);
    this.resize();
  }

  private addTable(): void {
    const top = new THREE.Mesh(
      new THREE.BoxGeometry(TABLE_LENGTH_M, TABLE_WIDTH_M, 0.03),
      new THREE.MeshStandardMaterial({ color: 0x1d4f91, roughness: 0.8 }),
    );
    top.position.z = -0.015;
    this.scene.add(top);

    const white = new THREE.MeshBasicMaterial({ color: 0xffffff });
    const line = (length: number, width: number, x: number, y: number) => {
      const m = new THREE.Mesh(new THREE.PlaneGeometry(length, width), white);
      m.position.set(x, y, 0.0005);
      this.scene.add(m);
    };
    const hx = TABLE_LENGTH_M / 2, hy = TABLE_WIDTH_M / 2, edge = 0.02;
    line(TABLE_LENGTH_M, edge, 0, hy - edge / 2);
    line(TABLE_LENGTH_M, edge, 0, -hy + edge / 2);
    line(edge, TABLE_WIDTH_M, hx - edge / 2, 0);
    line(edge, TABLE_WIDTH_M, -hx + edge / 2, 0);
    line(TABLE_LENGTH_M, 0.003, 0, 0);

    const net = new THREE.Mesh(
      new THREE.PlaneGeometry(TABLE_WIDTH_M + 0.305, NET_HEIGHT_M),
      new THREE.MeshBasicMaterial({ color: 0xe8e8e8, transparent: true, opacity: 0.35, side: THREE.DoubleSide }),
    );
    net.rotation.set(Math.PI / 2, Math.PI / 2, 0);
    net.position.set(0, 0, NET_HEIGHT_M / 2);
    this.scene.add(net);
    const tape = new THREE.Mesh(new THREE.BoxGeometry(0.004, TABLE_WIDTH_M + 0.305, 0.012), white);
    tape.position.set(0, 0, NET_HEIGHT_M - 0.006);
    this.scene.add(tape);

    const legMaterial = new THREE.MeshStandardMaterial({ color: 0x2a2f36 });
    for (const sx of [-1, 1]) {
      for (const sy of [-1, 1]) {
        const leg = new THREE.Mesh(new THREE.BoxGeometry(0.05, 0.05, 0.73), legMaterial);
        leg.position.set(sx * (hx - 0.3), sy * (hy - 0.15), -0.03 - 0.365);
        this.scene.add(leg);
      }
    }
    const grid = new THREE.GridHelper(10, 20, 0x2c3640, 0x1e262e);
    grid.rotation.x = Math.PI / 2;
    grid.position.z = -0.76;
    this.scene.add(grid);
  }

  // Racket frame (CONTRACTS.md): origin the centre of the red rubber's surface, z the red
  // normal, x from the handle towards the tip.
  private addRacket(): void {
    const shape = new THREE.Shape();
    shape.absellipse(0, 0, BLADE_ALONG_M, BLADE_ACROSS_M, 0, Math.PI * 2, false, 0);
    const thickness = 0.008;
    const make = (color: number, z: number) => {
      const material = new THREE.MeshStandardMaterial({ color, roughness: 0.6, transparent: true });
      this.racketMaterials.push(material);
      const face = new THREE.Mesh(new THREE.ExtrudeGeometry(shape, { depth: thickness / 2, bevelEnabled: false }), material);
      face.position.z = z;
      this.racket.add(face);
    };
    make(0xd42020, -thickness / 2);   // red rubber, its surface at z = 0
    make(0x151515, -thickness);       // black rubber behind it
    const woodMaterial = new THREE.MeshStandardMaterial({ color: 0xc89a5a, roughness: 0.7, transparent: true });
    this.racketMaterials.push(woodMaterial);
    const handle = new THREE.Mesh(new THREE.BoxGeometry(0.1, 0.026, 0.022), woodMaterial);
    handle.position.set(-BLADE_ALONG_M - 0.045, 0, -thickness / 2);
    this.racket.add(handle);
  }

  setRig(cameras: RigCamera[]): void {
    this.frustums.clear();
    for (const c of cameras) {
      const [fx, , cx, , fy, cy] = c.camera_matrix;
      const R = c.rotation_cam_from_table;  // row-major; table_from_cam = R^T
      const centre = new THREE.Vector3(...(c.centre_in_table as [number, number, number]));
      const depth = 0.25;
      const corner = (u: number, v: number) => {
        const d = [(u - cx) / fx * depth, (v - cy) / fy * depth, depth];
        return new THREE.Vector3(
          R[0] * d[0] + R[3] * d[1] + R[6] * d[2],
          R[1] * d[0] + R[4] * d[1] + R[7] * d[2],
          R[2] * d[0] + R[5] * d[1] + R[8] * d[2],
        ).add(centre);
      };
      const w = c.image_width, h = c.image_height;
      const k = [corner(0, 0), corner(w, 0), corner(w, h), corner(0, h)];
      const points: THREE.Vector3[] = [];
      for (let i = 0; i < 4; ++i) points.push(centre, k[i], k[i], k[(i + 1) % 4]);
      const colour = c.role === "ball" ? 0xffb347 : c.role === "racket" ? 0xff6b6b : 0x9ad0ff;
      this.frustums.add(new THREE.LineSegments(
        new THREE.BufferGeometry().setFromPoints(points), new THREE.LineBasicMaterial({ color: colour })));
      const label = makeLabel(c.name, colour);
      label.position.copy(centre).add(new THREE.Vector3(0, 0, 0.12));
      this.frustums.add(label);
    }
  }

  setBall(position: Vec3Like | undefined, measured: boolean, nowMs: number): void {
    if (!position) return;
    this.ball.visible = true;
    this.ball.position.set(position.x, position.y, position.z);
    (this.ball.material as THREE.MeshStandardMaterial).opacity = measured ? 1 : 0.5;
    if (nowMs - this.lastBallMs > 400) this.trailCount = 0;  // a gap: start a new trail
    this.lastBallMs = nowMs;
    if (this.trailCount === TRAIL_POINTS) {
      this.trailPositions.copyWithin(0, 3);
      this.trailCount--;
    }
    this.trailPositions.set([position.x, position.y, position.z], this.trailCount * 3);
    this.trailCount++;
  }

  // Hides the ball and its trail when nothing came for a while.
  expireBall(nowMs: number): void {
    if (nowMs - this.lastBallMs > 1500) {
      this.ball.visible = false;
      this.trailCount = 0;
    }
  }

  setPrediction(path: Vec3Like[], bounce: Vec3Like | undefined, crossing: Vec3Like | undefined): void {
    const attribute = this.path.geometry.getAttribute("position") as THREE.BufferAttribute;
    const n = Math.min(path.length, attribute.count);
    for (let i = 0; i < n; ++i) attribute.setXYZ(i, path[i].x, path[i].y, path[i].z);
    attribute.needsUpdate = true;
    this.path.geometry.setDrawRange(0, n);
    this.path.computeLineDistances();
    this.path.visible = n > 1;
    this.bounce.visible = !!bounce;
    if (bounce) this.bounce.position.set(bounce.x, bounce.y, 0.002);
    this.crossing.visible = !!crossing;
    if (crossing) this.crossing.position.set(crossing.x, crossing.y, crossing.z);
  }

  addMeasuredBounce(position: Vec3Like, sigmaX: number, sigmaY: number): void {
    const disc = new THREE.Mesh(
      new THREE.CircleGeometry(1, 32),
      new THREE.MeshBasicMaterial({ color: 0xff9a3c, transparent: true, opacity: 0.55, side: THREE.DoubleSide }),
    );
    disc.scale.set(Math.max(0.02, sigmaX), Math.max(0.02, sigmaY), 1);
    disc.position.set(position.x, position.y, 0.003);
    this.scene.add(disc);
    this.measuredBounces.push(disc);
    while (this.measuredBounces.length > 8) {
      const old = this.measuredBounces.shift()!;
      this.scene.remove(old);
      old.geometry.dispose();
      (old.material as THREE.Material).dispose();
    }
  }

  clearPrediction(): void {
    this.path.visible = this.bounce.visible = this.crossing.visible = false;
  }

  setRacket(r: RacketView | undefined): void {
    this.racket.visible = !!r;
    if (!r) return;
    this.racket.position.set(r.position.x, r.position.y, r.position.z);
    if (r.orientation) {
      const q = r.orientation;
      this.racket.quaternion.set(q.x, q.y, q.z, q.w).normalize();
    } else {
      // No handle seen: z along the normal, the handle pointing as far down as the plane allows.
      const z = new THREE.Vector3(r.normal.x, r.normal.y, r.normal.z).normalize();
      let x = new THREE.Vector3(0, 0, 1).addScaledVector(z, -z.z);
      if (x.lengthSq() < 1e-6) x = new THREE.Vector3(1, 0, 0).addScaledVector(z, -z.x);
      x.normalize();
      const y = new THREE.Vector3().crossVectors(z, x);
      this.racket.quaternion.setFromRotationMatrix(new THREE.Matrix4().makeBasis(x, y, z));
    }
    for (const m of this.racketMaterials) m.opacity = r.measured ? 1 : 0.45;
  }

  // Draws one frame; returns the draw calls made.
  render(): number {
    const n = this.trailCount;
    for (let i = 0; i < n; ++i) {
      const a = (i + 1) / n;  // oldest faint, newest bright
      this.trailColors.set([1.0 * a + 0.06 * (1 - a), 0.6 * a + 0.08 * (1 - a), 0.12 * a + 0.11 * (1 - a)], i * 3);
    }
    const geometry = this.trail.geometry;
    (geometry.getAttribute("position") as THREE.BufferAttribute).needsUpdate = true;
    (geometry.getAttribute("color") as THREE.BufferAttribute).needsUpdate = true;
    geometry.setDrawRange(0, n);
    this.controls.update();
    this.renderer.render(this.scene, this.camera);
    return this.renderer.info.render.calls;
  }

  private resize(): void {
    const w = Math.max(1, this.host.clientWidth), h = Math.max(1, this.host.clientHeight);
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
  }
}

function makeLabel(text: string, colour: number): THREE.Sprite {
  const canvas = document.createElement("canvas");
  canvas.width = 128;
  canvas.height = 48;
  const g = canvas.getContext("2d")!;
  g.font = "bold 30px system-ui, sans-serif";
  g.fillStyle = `#${colour.toString(16).padStart(6, "0")}`;
  g.textAlign = "center";
  g.textBaseline = "middle";
  g.fillText(text, 64, 24);
  const sprite = new THREE.Sprite(new THREE.SpriteMaterial({ map: new THREE.CanvasTexture(canvas), depthTest: false }));
  sprite.scale.set(0.2, 0.075, 1);
  return sprite;
}
