// The WebSocket stream: one binary ttvision.v1.Envelope per frame. Reconnects on its own with
// a growing delay (0.5 s doubling to 5 s) and changes topics with the one text message the
// server accepts ({"topics": [...]}).
import { fromBinary } from "@bufbuild/protobuf";
import { EnvelopeSchema, type Envelope } from "./gen/ttvision/v1/envelope_pb";

export type ConnectionState = "connecting" | "open" | "closed";

export interface StreamStats {
  messages: number;      // decoded since the page loaded
  bytes: number;
  reconnects: number;    // connections opened after the first
  gaps: number;          // messages the server dropped for us (seq gaps)
  lastSeq: bigint;
}

export class Stream {
  readonly stats: StreamStats = { messages: 0, bytes: 0, reconnects: 0, gaps: 0, lastSeq: -1n };
  private socket: WebSocket | null = null;
  private topics: string[];
  private delayMs = 500;
  private timer: number | undefined;
  private opened = 0;

  constructor(
    private readonly url: string,
    topics: string[],
    private readonly onEnvelope: (e: Envelope) => void,
    private readonly onState: (s: ConnectionState, detail: string) => void,
  ) {
    this.topics = [...topics];
  }

  connect(): void {
    window.clearTimeout(this.timer);
    const url = `${this.url}?topics=${this.topics.join(",")}`;
    this.onState("connecting", url);
    const ws = new WebSocket(url);
    ws.binaryType = "arraybuffer";
    this.socket = ws;
    ws.onopen = () => {
      if (this.opened++ > 0) this.stats.reconnects++;
      this.delayMs = 500;
      this.stats.lastSeq = -1n;
      this.onState("open", url);
    };
    ws.onmessage = (event: MessageEvent) => {
      if (!(event.data instanceof ArrayBuffer)) return;
      let envelope: Envelope;
      try {
        envelope = fromBinary(EnvelopeSchema, new Uint8Array(event.data));
      } catch (e) {
        console.warn("ttvision: undecodable stream message", e);
        return;
      }
      this.stats.messages++;
      this.stats.bytes += event.data.byteLength;
      if (this.stats.lastSeq >= 0n && envelope.seq > this.stats.lastSeq + 1n) {
        this.stats.gaps += Number(envelope.seq - this.stats.lastSeq - 1n);
      }
      this.stats.lastSeq = envelope.seq;
      this.onEnvelope(envelope);
    };
    ws.onclose = (event: CloseEvent) => {
      if (this.socket !== ws) return;
      this.socket = null;
      const why = event.reason || `code ${event.code}`;
      this.onState("closed", `${why}; reconnecting in ${(this.delayMs / 1000).toFixed(1)} s`);
      this.timer = window.setTimeout(() => this.connect(), this.delayMs);
      this.delayMs = Math.min(this.delayMs * 2, 5000);
    };
  }

  // Replaces the topic set, on the open connection when there is one.
  setTopics(topics: string[]): void {
    const next = [...new Set(topics)].sort();
    if (next.join(",") === [...this.topics].sort().join(",")) return;
    this.topics = next;
    if (this.socket && this.socket.readyState === WebSocket.OPEN) {
      this.socket.send(JSON.stringify({ topics: this.topics }));
    }
  }

  // Drops the connection now (e.g. after signing in, to present the new cookie).
  reconnectNow(): void {
    const ws = this.socket;
    this.socket = null;
    ws?.close();
    this.delayMs = 500;
    this.connect();
  }
}

// ws://host/ws or wss://host/ws for the page's own origin.
export function streamUrl(): string {
  const scheme = location.protocol === "https:" ? "wss:" : "ws:";
  return `${scheme}//${location.host}/ws`;
}
