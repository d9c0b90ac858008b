// The dashboard: decodes every stream message as it arrives, keeps only the latest state, and
// draws once per animation frame, so it keeps up at the full stream rate by skipping what the
// screen cannot show.
import "./style.css";
import type { Envelope } from "./gen/ttvision/v1/envelope_pb";
import type { BallPrediction } from "./gen/ttvision/v1/ball_pb";
import type { RacketPose } from "./gen/ttvision/v1/racket_pb";
import type { PipelineStatus } from "./gen/ttvision/v1/status_pb";
import { CameraPanel } from "./cameras";
import { CalibrationPanel, RecordingPanel, SignIn } from "./control";
import { TableScene, type RigCamera } from "./scene";
import { Stream, streamUrl, type ConnectionState } from "./stream";
import { StrokeBoard } from "./strokes";
import { api, ms } from "./ui";

const BASE_TOPICS = ["ball", "prediction", "racket", "stroke", "status", "calibration", "recording", "bounce"];
const CAMERA_TOPICS = ["preview", "observations"];

const $ = (id: string) => document.getElementById(id)!;

const scene = new TableScene($("view"));
const strokes = new StrokeBoard($("stroke-current"), $("tab-strokes"));
const cameras = new CameraPanel($("camera-cards"));
const calibration = new CalibrationPanel($("control-calibration"));
const recording = new RecordingPanel($("control-recording"));

// Counters for people (the footer) and for the browser test (window.ttvision).
const counters = {
  frames: 0,            // animation frames drawn
  byTopic: {} as Record<string, number>,
  ballsApplied: 0,      // ball states that reached the 3D view
  lagMs: 0,             // receipt minus publish time of the newest ball, ms (same host: clock-aligned)
  status: null as PipelineStatus | null,
};

let prediction: BallPrediction | null = null;
let predictionDirty = false;
let racket: RacketPose | null = null;
let racketMs = 0;
let rigCalibration = "?";

const connection = $("conn-state");
function onState(state: ConnectionState, detail: string): void {
  connection.textContent = state === "open" ? "live" : state === "connecting" ? "connecting" : "reconnecting";
  connection.className = `pill ${state === "open" ? "ok" : state === "connecting" ? "warn" : "bad"}`;
  connection.title = detail;
}

function onEnvelope(e: Envelope): void {
  const p = e.payload;
  if (!p.case) return;
  counters.byTopic[p.case] = (counters.byTopic[p.case] ?? 0) + 1;
  const now = Date.now();
  switch (p.case) {
    case "serverInfo":
      $("server-info").textContent = `ttvision ${p.value.serverVersion} · ${p.value.source} · ${p.value.frameRate} fps rig`;
      cameras.setCameras(p.value.cameras);
      void loadRig();
      break;
    case "ball":
      if (p.value.position) {
        scene.setBall(p.value.position, p.value.measured, now);
        counters.ballsApplied++;
      }
      counters.lagMs = now - Number(e.publishTimeNs / 1_000_000n);
      break;
    case "prediction":
      prediction = p.value;
      predictionDirty = true;
      break;
    case "racket":
      racket = p.value;
      racketMs = now;
      break;
    case "stroke":
      strokes.add(p.value);
      break;
    case "status":
      onStatus(p.value);
      break;
    case "image":
      cameras.onImage(p.value);
      break;
    case "observations":
      cameras.onObservations(p.value);
      break;
    case "calibration":
      calibration.onProgress(p.value);
      break;
    case "recording":
      recording.onStatus(p.value);
      break;
    case "bounce":
      if (p.value.position) scene.addMeasuredBounce(p.value.position, p.value.positionSigmaXM, p.value.positionSigmaYM);
      break;
  }
}

function onStatus(s: PipelineStatus): void {
  counters.status = s;
  $("health").textContent =
    `${s.fps.toFixed(0)} fps · latency ${ms(s.latencyP50S)} p50, ${ms(s.latencyP99S)} p99 · ` +
    `${s.frameSetsDropped} sets dropped · ${s.messagesDropped} msgs dropped · ${s.clients} clients`;
  $("rec-dot").style.visibility = s.recording ? "visible" : "hidden";
  cameras.onStatus(s.cameras);
  if (s.calibrationId !== rigCalibration) {
    rigCalibration = s.calibrationId;
    void loadRig();
  }
}

async function loadRig(): Promise<void> {
  try {
    const rig = await api<{ cameras: RigCamera[]; calibration: string }>("GET", "/api/rig");
    scene.setRig(rig.cameras);
    $("rig-info").textContent = `calibration: ${rig.calibration}`;
  } catch (e) {
    $("rig-info").textContent = `rig: ${(e as Error).message}`;
  }
}

const stream = new Stream(streamUrl(), BASE_TOPICS, onEnvelope, onState);
new SignIn($("signin-host"), () => {
  stream.reconnectNow();
  void calibration.refresh();
  void recording.refresh();
});

// Tabs; the camera topics are asked for only while the cameras are on screen.
const tabs = ["strokes", "cameras", "control"];
function showTab(name: string): void {
  for (const t of tabs) {
    $(`tab-${t}`).hidden = t !== name;
    $(`tabbtn-${t}`).classList.toggle("active", t === name);
  }
  stream.setTopics(name === "cameras" ? [...BASE_TOPICS, ...CAMERA_TOPICS] : BASE_TOPICS);
}
for (const t of tabs) $(`tabbtn-${t}`).onclick = () => showTab(t);
showTab("strokes");

function frame(): void {
  const now = Date.now();
  if (predictionDirty && prediction) {
    predictionDirty = false;
    const path = prediction.path.map((t) => t.position!).filter(Boolean);
    scene.setPrediction(path, prediction.nextBounce?.position, prediction.hittingPlane?.point?.position);
  }
  scene.expireBall(now);
  if (prediction && now - Number(prediction.timestampNs / 1_000_000n) > 1500) {
    prediction = null;
    scene.clearPrediction();
  }
  scene.setRacket(racket && now - racketMs < 1000 && racket.position && racket.normal
    ? {
        position: racket.position,
        normal: racket.normal,
        orientation: racket.orientationValid ? racket.orientation : undefined,
        measured: racket.measured,
      }
    : undefined);
  scene.render();
  strokes.render(now);
  if (!$("tab-cameras").hidden) cameras.render();
  counters.frames++;
  if (counters.frames % 30 === 0) {
    $("footer").textContent = `${stream.stats.messages} messages · ${(stream.stats.bytes / 1e6).toFixed(1)} MB · ` +
      `${stream.stats.gaps} skipped by the server · ${stream.stats.reconnects} reconnects · lag ${counters.lagMs} ms`;
  }
  requestAnimationFrame(frame);
}

stream.connect();
requestAnimationFrame(frame);

declare global {
  interface Window { ttvision: unknown }
}
window.ttvision = { counters, stream: stream.stats, strokes: strokes.strokes, imagesShown: () => cameras.imagesShown() };

