// Strokes for the coach: the latest stroke large with its probabilities, counts per type, a
// timeline of the last two minutes, and a summary of the session (since the page opened or the
// coach pressed "New session"), downloadable as CSV.
import type { StrokeEvent } from "./gen/ttvision/v1/stroke_pb";
import { el } from "./ui";

export const STROKE_NAMES = ["Counter hit", "Left spin", "Right spin", "Top spin", "Back spin"];
export const STROKE_COLOURS = ["#f5c542", "#4dc3ff", "#b78cff", "#ff6b6b", "#5ee08a"];
const TIMELINE_S = 120;

export interface StrokeRecord {
  id: number;
  type: number;            // 1..5 (StrokeType); 0: the classifier abstained
  probabilities: number[]; // 5 values, index = type - 1
  timeMs: number;          // contact instant, ms since the Unix epoch
  speed: number;           // racket speed, m/s
  trigger: number;
}

export class StrokeBoard {
  readonly strokes: StrokeRecord[] = [];
  private sessionStartMs = Date.now();
  private readonly label: HTMLElement;
  private readonly detail: HTMLElement;
  private readonly bars: HTMLElement[] = [];
  private readonly barValues: HTMLElement[] = [];
  private readonly counts: HTMLElement[] = [];
  private readonly timeline: HTMLCanvasElement;
  private readonly summary: HTMLElement;
  private lastShownId = -1;
  private lastMs = 0;

  constructor(current: HTMLElement, history: HTMLElement) {
    this.label = el("div", { class: "stroke-label", id: "stroke-label" }, "Waiting for a stroke");
    this.detail = el("div", { class: "stroke-detail", id: "stroke-detail" }, "");
    const probs = el("div", { class: "probs" });
    STROKE_NAMES.forEach((name, i) => {
      const fill = el("div", { class: "bar-fill" });
      fill.style.background = STROKE_COLOURS[i];
      const value = el("span", { class: "bar-value" }, "");
      probs.append(el("div", { class: "prob" }, el("span", { class: "bar-name" }, name),
        el("div", { class: "bar" }, fill), value));
      this.bars.push(fill);
      this.barValues.push(value);
    });
    current.append(this.label, this.detail, probs);

    const countRow = el("div", { class: "counts", id: "stroke-counts" });
    STROKE_NAMES.forEach((name, i) => {
      const n = el("div", { class: "count-n" }, "0");
      n.style.color = STROKE_COLOURS[i];
      countRow.append(el("div", { class: "count" }, n, el("div", { class: "count-name" }, name)));
      this.counts.push(n);
    });
    this.timeline = el("canvas", { class: "timeline", id: "stroke-timeline", width: "600", height: "70" }) as HTMLCanvasElement;
    this.summary = el("div", { class: "summary", id: "stroke-summary" });
    const reset = el("button", { id: "session-reset" }, "New session");
    reset.onclick = () => this.reset();
    const download = el("button", { id: "session-csv" }, "Download CSV");
    download.onclick = () => this.downloadCsv();
    history.append(
      el("h3", {}, "This session"), countRow,
      el("h3", {}, `Last ${TIMELINE_S / 60} minutes`), this.timeline,
      el("h3", {}, "Summary"), this.summary, el("div", { class: "row" }, reset, download));
    this.renderSummary();
  }

  add(s: StrokeEvent): void {
    const probabilities = Array.from({ length: 5 }, (_, i) => s.probabilities[i] ?? 0);
    this.strokes.push({
      id: s.strokeId,
      type: s.type,
      probabilities,
      timeMs: Number(s.timestampNs / 1_000_000n),
      speed: s.racketSpeed,
      trigger: s.trigger,
    });
    if (this.strokes.length > 5000) this.strokes.splice(0, this.strokes.length - 5000);
    this.renderSummary();
  }

  // Called once per animation frame: cheap unless something changed.
  render(nowMs: number): void {
    const last = this.strokes[this.strokes.length - 1];
    if (last && last.id !== this.lastShownId) {
      this.lastShownId = last.id;
      const i = last.type - 1;
      if (last.type === 0) {
        // The classifier abstained (stroke.abstain_below): say so, with the likeliest type.
        const likely = last.probabilities.indexOf(Math.max(...last.probabilities));
        this.label.textContent = `Unsure: ${STROKE_NAMES[likely] ?? "?"}?`;
        this.label.style.color = "#aaa";
      } else {
        this.label.textContent = STROKE_NAMES[i] ?? "Unknown";
        this.label.style.color = STROKE_COLOURS[i] ?? "#ddd";
      }
      this.label.classList.remove("flash");
      void this.label.offsetWidth;
      this.label.classList.add("flash");
      last.probabilities.forEach((p, k) => {
        this.bars[k].style.width = `${(100 * p).toFixed(1)}%`;
        this.barValues[k].textContent = `${Math.round(100 * p)} %`;
      });
    }
    if (last) {
      const ago = Math.max(0, (nowMs - last.timeMs) / 1000);
      this.detail.textContent =
        `#${last.id} · ${(100 * Math.max(...last.probabilities)).toFixed(0)} % sure · racket ${last.speed.toFixed(1)} m/s · ${ago.toFixed(0)} s ago`;
    }
    if (nowMs - this.lastMs > 250) {
      this.lastMs = nowMs;
      this.drawTimeline(nowMs);
    }
  }

  private session(): StrokeRecord[] {
    return this.strokes.filter((s) => s.timeMs >= this.sessionStartMs);
  }

  private reset(): void {
    this.sessionStartMs = Date.now();
    this.renderSummary();
  }

  private renderSummary(): void {
    const session = this.session();
    const byType = STROKE_NAMES.map((_, i) => session.filter((s) => s.type === i + 1));
    byType.forEach((list, i) => (this.counts[i].textContent = String(list.length)));
    const minutes = Math.max((Date.now() - this.sessionStartMs) / 60000, 1e-9);
    const rows = byType.map((list, i) => {
      const share = session.length ? (100 * list.length) / session.length : 0;
      const sure = list.length ? list.reduce((a, s) => a + s.probabilities[i], 0) / list.length : 0;
      const speed = list.length ? list.reduce((a, s) => a + s.speed, 0) / list.length : 0;
      return `<tr><td style="color:${STROKE_COLOURS[i]}">${STROKE_NAMES[i]}</td><td>${list.length}</td>` +
        `<td>${share.toFixed(0)} %</td><td>${list.length ? (100 * sure).toFixed(0) + " %" : "-"}</td>` +
        `<td>${list.length ? speed.toFixed(1) : "-"}</td></tr>`;
    });
    this.summary.innerHTML =
      `<p>${session.length} strokes in ${minutes.toFixed(1)} min (${(session.length / minutes).toFixed(1)} per minute), ` +
      `since ${new Date(this.sessionStartMs).toLocaleTimeString()}</p>` +
      `<table><thead><tr><th>type</th><th>n</th><th>share</th><th>sure</th><th>m/s</th></tr></thead>` +
      `<tbody>${rows.join("")}</tbody></table>`;
  }

  private drawTimeline(nowMs: number): void {
    const c = this.timeline;
    const w = (c.width = c.clientWidth || 600), h = c.height;
    const g = c.getContext("2d")!;
    g.clearRect(0, 0, w, h);
    g.strokeStyle = "#2a3440";
    g.fillStyle = "#7d8a99";
    g.font = "11px system-ui, sans-serif";
    for (let s = 0; s <= TIMELINE_S; s += 30) {
      const x = w - (s / TIMELINE_S) * w;
      g.beginPath();
      g.moveTo(x, 0);
      g.lineTo(x, h - 14);
      g.stroke();
      g.fillText(s === 0 ? "now" : `-${s} s`, Math.min(Math.max(x - 12, 0), w - 30), h - 2);
    }
    const lane = (h - 18) / 5;
    for (const s of this.strokes) {
      const age = (nowMs - s.timeMs) / 1000;
      if (age > TIMELINE_S || age < -5) continue;
      const x = w - (age / TIMELINE_S) * w;
      g.fillStyle = STROKE_COLOURS[s.type - 1] ?? "#ddd";
      g.beginPath();
      g.arc(x, 2 + lane * (s.type - 0.5), Math.min(lane / 2, 5), 0, Math.PI * 2);
      g.fill();
    }
  }

  private downloadCsv(): void {
    const lines = ["stroke_id,time_iso,type,probability,racket_speed_mps"];
    for (const s of this.session()) {
      lines.push([s.id, new Date(s.timeMs).toISOString(), s.type === 0 ? "Unsure" : STROKE_NAMES[s.type - 1] ?? s.type,
        s.probabilities[s.type - 1]?.toFixed(3), s.speed.toFixed(3)].join(","));
    }
    const a = document.createElement("a");
    a.href = URL.createObjectURL(new Blob([lines.join("\n") + "\n"], { type: "text/csv" }));
    a.download = `strokes-${new Date(this.sessionStartMs).toISOString().slice(0, 19)}.csv`;
    a.click();
    URL.revokeObjectURL(a.href);
  }
}
