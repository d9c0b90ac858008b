// Control: sign-in with the token (traded for the server's session cookie), calibration
// sessions (start, capture, solve, apply, roll back, cancel) with live progress from the
// /calibration topic, and recordings (start, stop, list, download, delete).
import type { CalibrationProgress, CaptureResult, RecordingStatus } from "./gen/ttvision/v1/status_pb";
import { CalibrationState, RecordingState } from "./gen/ttvision/v1/status_pb";
import { api, el, formatBytes } from "./ui";

const CAL_STATES: Record<number, string> = {
  [CalibrationState.UNSPECIFIED]: "-",
  [CalibrationState.COLLECTING]: "collecting",
  [CalibrationState.SOLVING]: "solving",
  [CalibrationState.SOLVED]: "solved",
  [CalibrationState.APPLIED]: "applied",
  [CalibrationState.FAILED]: "failed",
  [CalibrationState.CANCELLED]: "cancelled",
};

function button(id: string, text: string, onClick: () => Promise<void> | void): HTMLButtonElement {
  const b = el("button", { id }, text);
  b.onclick = async () => {
    b.disabled = true;
    try {
      await onClick();
    } finally {
      b.disabled = false;
    }
  };
  return b;
}

export class SignIn {
  private readonly state = el("span", { id: "auth-state", class: "pill" }, "...");
  private readonly token = el("input", { id: "token", type: "password", placeholder: "control token", autocomplete: "current-password" });
  private readonly submit = el("button", { id: "signin", type: "submit" }, "Sign in");
  private readonly message = el("span", { class: "message", id: "auth-message" }, "");
  authenticated = false;

  constructor(host: HTMLElement, private readonly onSignedIn: () => void) {
    const form = el("form", { class: "signin" }, this.state, this.token, this.submit, this.message);
    form.onsubmit = (e) => {
      e.preventDefault();
      void this.signIn();
    };
    host.append(form);
    void this.refresh();
  }

  async refresh(): Promise<void> {
    try {
      const s = await api<{ authenticated: boolean; open_reads: boolean }>("GET", "/api/session");
      this.authenticated = s.authenticated;
      this.token.hidden = this.submit.hidden = s.authenticated;
      this.state.textContent = s.authenticated ? "signed in" : s.open_reads ? "viewing (sign in to control)" : "sign in";
      this.state.className = `pill ${s.authenticated ? "ok" : "warn"}`;
    } catch (e) {
      this.state.textContent = "offline";
      this.state.className = "pill bad";
    }
  }

  private async signIn(): Promise<void> {
    this.message.textContent = "";
    try {
      await api("POST", "/api/session", { token: this.token.value.trim() });
      this.token.value = "";
      await this.refresh();
      this.onSignedIn();
    } catch (e) {
      this.message.textContent = (e as Error).message;
    }
  }
}

interface CameraReport { camera: string; rms_px: number }
interface CalibrationReport {
  rms_px: number;
  intrinsics?: CameraReport[];
  bundle?: { rms_px: number; cameras: CameraReport[] };
}

// lastCapture in the JSON of GET /api/calibration/{id} (protobuf's JSON mapping).
interface CaptureJson { captureId?: number; done?: boolean; ok?: boolean; cameras?: string[]; message?: string }

export class CalibrationPanel {
  private id = "";
  // The capture asked for and not finished yet: POST .../capture answers 202 with its capture_id;
  // its result comes in the progress (lastCapture), on the /calibration topic or by polling.
  private pendingCapture = 0;
  private readonly mode = el("select", { id: "cal-mode" },
    ...["full", "intrinsics", "extrinsics", "table"].map((m) => el("option", { value: m }, m)));
  private readonly auto = el("input", { id: "cal-auto", type: "checkbox", checked: "" });
  private readonly state = el("div", { id: "cal-state", class: "cal-state" }, "No calibration session");
  private readonly table = el("table", { id: "cal-cameras", class: "cal-table" });
  private readonly message = el("div", { id: "cal-message", class: "message" }, "");
  private readonly inUse = el("div", { id: "cal-in-use", class: "muted" }, "");

  constructor(host: HTMLElement) {
    host.append(
      el("h3", {}, "Calibration"),
      el("div", { class: "row" }, el("label", {}, "Mode ", this.mode),
        el("label", {}, this.auto, " capture views automatically"),
        button("cal-start", "Start", () => this.call("POST", "/api/calibration",
          { mode: this.mode.value, auto_capture: this.auto.checked }))),
      el("div", { class: "row" },
        button("cal-capture", "Capture view", () => this.capture()),
        button("cal-solve", "Solve", () => this.call("POST", `/api/calibration/${this.id}/solve`)),
        button("cal-apply", "Apply", () => this.call("POST", `/api/calibration/${this.id}/apply`)),
        button("cal-cancel", "Cancel", () => this.call("DELETE", `/api/calibration/${this.id}`)),
        button("cal-rollback", "Roll back", () => this.call("POST", "/api/calibration/rollback"))),
      this.state, this.table, this.message, this.inUse);
    void this.refresh();
  }

  private async call(method: string, path: string, body?: unknown): Promise<void> {
    this.message.textContent = "";
    try {
      const reply = await api<Record<string, unknown>>(method, path, body);
      if (typeof reply.id === "string" && path === "/api/calibration") this.id = reply.id;
      if (path.endsWith("/solve") || path.endsWith("/apply") || path.endsWith("/rollback")) {
        setTimeout(() => void this.refresh(), 500);
      }
      await this.refresh();
    } catch (e) {
      this.message.textContent = (e as Error).message;
    }
  }

  private async capture(): Promise<void> {
    this.message.textContent = "";
    const id = this.id;
    try {
      const reply = await api<{ capture_id?: number; captured?: string[] }>("POST", `/api/calibration/${id}/capture`);
      if (reply.captured) {
        // A server that answers 200 with the result.
        this.message.textContent = `Captured: ${reply.captured.join(", ") || "no camera"}`;
        return;
      }
      const mine = reply.capture_id ?? 0;
      this.pendingCapture = mine;
      this.message.textContent = mine ? "capturing..." : "Capture asked for";
      // The stream normally brings the result; poll too, in case it is reconnecting.
      const deadline = Date.now() + 30000;
      while (mine !== 0 && this.pendingCapture === mine && Date.now() < deadline) {
        await new Promise((resolve) => setTimeout(resolve, 500));
        if (this.pendingCapture !== mine) break;
        const s = await api<{ state: string; lastCapture?: CaptureJson }>("GET", `/api/calibration/${id}`);
        if (s.lastCapture) this.showCapture(s.lastCapture);
        if (this.pendingCapture === mine && s.state !== "CALIBRATION_STATE_COLLECTING") {
          this.pendingCapture = 0;
          this.message.textContent = "Not captured: the session is no longer collecting";
        }
      }
      if (mine !== 0 && this.pendingCapture === mine) {
        this.pendingCapture = 0;
        this.message.textContent = "Not captured: no result from the server in 30 s";
      }
    } catch (e) {
      this.pendingCapture = 0;
      this.message.textContent = (e as Error).message;
    }
  }

  // The result of the pending capture, once it is done.
  private showCapture(c: CaptureResult | CaptureJson): void {
    if (!this.pendingCapture || c.captureId !== this.pendingCapture || !c.done) return;
    this.pendingCapture = 0;
    const cameras = c.cameras ?? [];
    this.message.textContent = c.ok
      ? `Captured: ${cameras.join(", ") || "no camera"}`
      : `Not captured: ${c.message || "the board was not found"}`;
  }

  // The sessions list and the calibration in use; the solved session's report RMS.
  async refresh(): Promise<void> {
    try {
      const list = await api<{ active: string; in_use: { id: string; file: string; exists: boolean; previous?: boolean } }>(
        "GET", "/api/calibration");
      if (list.active) this.id = list.active;
      this.inUse.textContent = list.in_use.id
        ? `In use: ${list.in_use.id} (${list.in_use.file})`
        : `In use: the source's own calibration${list.in_use.exists ? ` (${list.in_use.file})` : ""}`;
      if (this.id) {
        const s = await api<{ state: string; rmsPx: number; report?: CalibrationReport }>(
          "GET", `/api/calibration/${this.id}`);
        if (s.report) {
          const per = (s.report.bundle?.cameras ?? s.report.intrinsics ?? []).map((c) => `${c.camera} ${c.rms_px?.toFixed(3)} px`).join(", ");
          this.message.textContent = `Report: RMS ${s.rmsPx.toFixed(3)} px${per ? ` (${per})` : ""}`;
        }
      }
    } catch (e) {
      this.inUse.textContent = (e as Error).message;
    }
  }

  onProgress(p: CalibrationProgress): void {
    this.id = p.id;
    const state = CAL_STATES[p.state] ?? "-";
    const placements = p.placementViews.length ? ` · placements ${p.placementViews.join("/")}` : "";
    this.state.textContent =
      `Session ${p.id} · ${p.mode ? this.modeName(p) : ""} · ${state} · step ${p.step || "-"}` +
      (p.rmsPx > 0 ? ` · RMS ${p.rmsPx.toFixed(3)} px` : "") +
      ` · stereo views ${p.extrinsicsViews}${placements}` + (p.message ? ` — ${p.message}` : "");
    this.state.className = `cal-state state-${state}`;
    this.table.innerHTML = "<tr><th>camera</th><th>views</th><th>rejected</th><th>coverage</th><th>RMS</th><th>board</th></tr>" +
      p.cameras.map((c) => `<tr><td>${c.camera}</td><td>${c.views}</td><td>${c.viewsRejected}</td>` +
        `<td><div class="bar small"><div class="bar-fill" style="width:${(100 * c.coverage).toFixed(0)}%"></div></div> ` +
        `${(100 * c.coverage).toFixed(0)} %</td><td>${c.rmsPx > 0 ? c.rmsPx.toFixed(3) : "-"}</td>` +
        `<td>${c.boardVisible ? "seen" : "-"}</td></tr>`).join("");
    if (p.lastCapture) this.showCapture(p.lastCapture);
    if (p.state === CalibrationState.SOLVED || p.state === CalibrationState.APPLIED) void this.refresh();
  }

  private modeName(p: CalibrationProgress): string {
    return ["", "intrinsics", "extrinsics", "table", "full"][p.mode] ?? "";
  }
}

interface RecordingJson {
  id: string;
  state: string;
  bytes: string;
  messages: string;
  images?: string;
  imagesMode?: string;
  path: string;
}

export class RecordingPanel {
  private readonly images = el("select", { id: "rec-images" },
    ...["none", "preview", "lossless"].map((m) => el("option", { value: m }, m)));
  private readonly live = el("div", { id: "rec-live", class: "muted" }, "Not recording");
  private readonly list = el("table", { id: "rec-list", class: "rec-table" });
  private readonly message = el("div", { id: "rec-message", class: "message" }, "");
  private running = "";
  // A recording whose stop answered 202 (RECORDING_STATE_STOPPING): the writer is finishing its
  // file; the final state comes on /recording and the list is refreshed then.
  private stopping = "";

  constructor(host: HTMLElement) {
    host.append(
      el("h3", {}, "Recording"),
      el("div", { class: "row" }, el("label", {}, "Images ", this.images),
        button("rec-start", "Start recording", () => this.start()),
        button("rec-stop", "Stop", () => this.stop()),
        button("rec-refresh", "Refresh list", () => this.refresh())),
      this.live, this.message, this.list);
    void this.refresh();
  }

  private async start(): Promise<void> {
    this.message.textContent = "";
    try {
      const r = await api<{ id: string }>("POST", "/api/recordings", { images: this.images.value });
      this.running = r.id;
      await this.refresh();
    } catch (e) {
      this.message.textContent = (e as Error).message;
    }
  }

  private async stop(): Promise<void> {
    this.message.textContent = "";
    try {
      if (!this.running) await this.refresh();
      if (!this.running) throw new Error("no recording is running");
      const id = this.running;
      const reply = await api<{ state?: string }>("POST", `/api/recordings/${id}/stop`);
      this.running = "";
      if (reply.state === "RECORDING_STATE_STOPPING") {
        this.stopping = id;
        this.live.textContent = `Stopping ${id}: finishing the file...`;
        this.live.className = "muted";
      }
      await this.refresh();
    } catch (e) {
      this.message.textContent = (e as Error).message;
    }
  }

  async refresh(): Promise<void> {
    try {
      const { recordings } = await api<{ recordings: RecordingJson[] }>("GET", "/api/recordings");
      const running = recordings.find((r) => r.state === "RECORDING_STATE_RECORDING");
      this.running = running ? running.id : "";
      this.list.innerHTML = "<tr><th>recording</th><th>state</th><th>size</th><th>messages</th><th></th></tr>";
      for (const r of [...recordings].reverse()) {
        const state = r.state.replace("RECORDING_STATE_", "").toLowerCase();
        const row = el("tr", { "data-recording": r.id },
          el("td", {}, r.id), el("td", {}, state), el("td", {}, formatBytes(Number(r.bytes))), el("td", {}, r.messages));
        const actions = el("td", {});
        if (state !== "recording" && state !== "stopping") {
          actions.append(el("a", { href: `/api/recordings/${encodeURIComponent(r.id)}`, download: `${r.id}.mcap` }, "download"), " ");
          const del = el("button", { class: "link" }, "delete");
          del.onclick = async () => {
            try {
              await api("DELETE", `/api/recordings/${encodeURIComponent(r.id)}`);
            } catch (e) {
              this.message.textContent = (e as Error).message;
            }
            await this.refresh();
          };
          actions.append(del);
        }
        row.append(actions);
        this.list.append(row);
      }
    } catch (e) {
      this.message.textContent = (e as Error).message;
    }
  }

  onStatus(r: RecordingStatus): void {
    if (r.state === RecordingState.RECORDING) {
      this.running = r.id;
      this.live.textContent = `Recording ${r.id}: ${formatBytes(Number(r.bytes))}, ${r.messages} messages, ` +
        `${r.images} images (${r.imagesDropped} dropped), ${formatBytes(r.writeRateBps)}/s` + (r.message ? ` — ${r.message}` : "");
      this.live.className = "recording";
    } else if (r.state === RecordingState.STOPPING) {
      this.stopping = r.id;
      if (this.running === r.id) this.running = "";
      this.live.textContent = `Stopping ${r.id}: finishing the file...`;
      this.live.className = "muted";
    } else {
      this.live.textContent = r.state === RecordingState.FAILED ? `Recording ${r.id} failed: ${r.message}` : `Stopped ${r.id}`;
      this.live.className = "muted";
      if (this.running === r.id || this.stopping === r.id) {
        this.running = "";
        this.stopping = "";
        void this.refresh();
      }
    }
  }
}
