// One card per camera: the live preview (JPEG from the /<camera>/image topic) with that frame's
// detections drawn over it (ball circles, racket ellipse and outline from
// /<camera>/observations), and the camera's health from /status.
import type { CameraImage, CameraObservations } from "./gen/ttvision/v1/camera_pb";
import { ImageEncoding } from "./gen/ttvision/v1/camera_pb";
import { CameraState, type CameraStatus } from "./gen/ttvision/v1/status_pb";
import { el, ms } from "./ui";

const STATE_NAMES: Record<number, string> = {
  [CameraState.UNSPECIFIED]: "unknown",
  [CameraState.STARTING]: "starting",
  [CameraState.STREAMING]: "streaming",
  [CameraState.STALLED]: "stalled",
  [CameraState.DISCONNECTED]: "disconnected",
  [CameraState.ERROR]: "error",
};

interface Card {
  root: HTMLElement;
  img: HTMLImageElement;
  overlay: HTMLCanvasElement;
  health: HTMLElement;
  state: HTMLElement;
  observations: CameraObservations[];  // the last second or so, newest last
  pendingImage: CameraImage | null;    // newest image not yet shown
  shownUrl: string;                    // the blob URL on screen
  loadingUrl: string;                  // the one being decoded, if any
  sensorWidth: number;
  sensorHeight: number;
  images: number;
}

export class CameraPanel {
  private readonly cards = new Map<string, Card>();

  constructor(private readonly host: HTMLElement) {}

  setCameras(cameras: { name: string; role: string; imageWidth: number; imageHeight: number }[]): void {
    for (const name of [...this.cards.keys()]) {
      if (!cameras.some((c) => c.name === name)) {
        this.cards.get(name)!.root.remove();
        this.cards.delete(name);
      }
    }
    for (const c of cameras) {
      if (this.cards.has(c.name)) continue;
      const img = el("img", { class: "preview", alt: `${c.name} preview` });
      const overlay = el("canvas", { class: "overlay" }) as HTMLCanvasElement;
      const state = el("span", { class: "pill" }, "-");
      const health = el("div", { class: "health" }, "no status yet");
      const root = el("div", { class: "camera-card", "data-camera": c.name },
        el("div", { class: "camera-title" }, el("b", {}, c.name), ` ${c.role} · ${c.imageWidth}x${c.imageHeight} `, state),
        el("div", { class: "preview-box" }, img, overlay), health);
      this.host.append(root);
      this.cards.set(c.name, {
        root, img, overlay, health, state, observations: [], pendingImage: null, shownUrl: "", loadingUrl: "",
        sensorWidth: c.imageWidth, sensorHeight: c.imageHeight, images: 0,
      });
    }
  }

  onImage(image: CameraImage): void {
    const card = this.cards.get(image.camera);
    if (card) card.pendingImage = image;  // only the newest is decoded
  }

  onObservations(o: CameraObservations): void {
    const card = this.cards.get(o.camera);
    if (!card) return;
    card.observations.push(o);
    if (card.observations.length > 400) card.observations.splice(0, card.observations.length - 400);
  }

  onStatus(cameras: CameraStatus[]): void {
    for (const s of cameras) {
      const card = this.cards.get(s.name);
      if (!card) continue;
      const name = STATE_NAMES[s.state] ?? "unknown";
      card.state.textContent = name;
      card.state.className = `pill state-${name}`;
      card.health.textContent =
        `${s.fps.toFixed(0)} fps · latency ${ms(s.latencyP50S)} / ${ms(s.latencyP99S)} (p50/p99) · ` +
        `${s.frames} frames, ${s.framesDropped} dropped` +
        (s.exposureS > 0 ? ` · ${(s.exposureS * 1e3).toFixed(2)} ms, ${s.gainDb.toFixed(1)} dB` : "") +
        (s.message ? ` · ${s.message}` : "");
    }
  }

  // Shows the newest images (called once per animation frame while the panel is visible).
  render(): void {
    for (const card of this.cards.values()) {
      const image = card.pendingImage;
      if (!image) continue;
      card.pendingImage = null;
      if (image.encoding !== ImageEncoding.JPEG && image.encoding !== ImageEncoding.PNG) continue;
      const type = image.encoding === ImageEncoding.PNG ? "image/png" : "image/jpeg";
      const url = URL.createObjectURL(new Blob([image.data as BlobPart], { type }));
      // An image still loading is replaced (its onload will never fire): free it now.
      if (card.loadingUrl) URL.revokeObjectURL(card.loadingUrl);
      card.loadingUrl = url;
      card.img.onload = () => {
        if (card.shownUrl) URL.revokeObjectURL(card.shownUrl);
        card.shownUrl = url;
        card.loadingUrl = "";
        this.drawOverlay(card, image);
      };
      card.img.src = url;
      card.images++;
    }
  }

  imagesShown(): number {
    let n = 0;
    for (const c of this.cards.values()) n += c.images;
    return n;
  }

  private drawOverlay(card: Card, image: CameraImage): void {
    const canvas = card.overlay;
    canvas.width = image.width;
    canvas.height = image.height;
    const g = canvas.getContext("2d")!;
    g.clearRect(0, 0, canvas.width, canvas.height);
    // The observations of this image's frame, else the newest before it.
    let o: CameraObservations | undefined;
    for (let i = card.observations.length - 1; i >= 0; --i) {
      if (card.observations[i].frame <= image.frame) {
        o = card.observations[i];
        break;
      }
    }
    if (!o || image.frame - o.frame > 30n) return;
    const s = image.scale > 0 ? image.scale : image.width / card.sensorWidth;
    g.lineWidth = 2;
    for (const b of o.balls) {
      if (!b.center) continue;
      g.strokeStyle = b.used ? "#ffb347" : "#888";
      g.beginPath();
      g.arc(b.center.u * s, b.center.v * s, Math.max(4, b.radiusPx * s + 3), 0, Math.PI * 2);
      g.stroke();
    }
    const r = o.racket;
    if (r?.center) {
      g.strokeStyle = "#ff5a5a";
      g.beginPath();
      g.ellipse(r.center.u * s, r.center.v * s, r.semiMajorPx * s, r.semiMinorPx * s, r.angleRad, 0, Math.PI * 2);
      g.stroke();
      if (r.contour.length > 2) {
        g.strokeStyle = "#ffd0d0";
        g.lineWidth = 1;
        g.beginPath();
        r.contour.forEach((p, i) => (i ? g.lineTo(p.u * s, p.v * s) : g.moveTo(p.u * s, p.v * s)));
        g.closePath();
        g.stroke();
      }
    }
  }
}
