// The WebSocket feed (/ws, docs/api.md): hello, event, telemetry and state messages.
// Reconnects with back-off; after every (re)connect it asks for the events it has not seen
// yet with {"type":"subscribe","run":R,"after":LAST_SEQ}, so the log has no gap and, since
// events at or below the last seen seq are dropped here, no duplicate either.

export class LiveFeed {
  /// urlFn: () => ws URL; handlers: {onHello, onEvent, onTelemetry, onState, onLink}.
  /// cursor: () => {run, after} of the run being followed (run null = none yet).
  constructor(urlFn, cursor, handlers, rateHz = 5) {
    this.urlFn = urlFn;
    this.cursor = cursor;
    this.h = handlers;
    this.rateHz = rateHz;
    this.ws = null;
    this.closed = false;
    this.backoffMs = 500;
    this.timer = null;
  }

  start() {
    this.closed = false;
    this.connect();
  }

  stop() {
    this.closed = true;
    clearTimeout(this.timer);
    if (this.ws) this.ws.close();
    this.ws = null;
  }

  subscribe(run, after) {
    this.send({ type: "subscribe", run, after, rate_hz: this.rateHz });
  }

  send(obj) {
    if (this.ws && this.ws.readyState === WebSocket.OPEN) this.ws.send(JSON.stringify(obj));
  }

  connect() {
    let ws;
    try {
      ws = new WebSocket(this.urlFn());
    } catch (e) {
      this.h.onLink?.("down", e.message);
      this.retry();
      return;
    }
    this.ws = ws;
    this.h.onLink?.("connecting");
    ws.onopen = () => {
      this.backoffMs = 500;
      this.h.onLink?.("up");
      // Re-subscribe from what we already have; the hello that follows may switch runs.
      const { run, after } = this.cursor();
      if (run != null) this.subscribe(run, after);
    };
    ws.onmessage = (msg) => {
      let m;
      try {
        m = JSON.parse(msg.data);
      } catch {
        return;
      }
      switch (m.type) {
        case "hello": this.h.onHello?.(m); break;
        case "event": this.h.onEvent?.(m); break;
        case "telemetry": this.h.onTelemetry?.(m); break;
        case "state": this.h.onState?.(m); break;
        default: break;
      }
    };
    ws.onclose = () => {
      if (this.ws === ws) this.ws = null;
      if (this.closed) return;
      this.h.onLink?.("down");
      this.retry();
    };
    ws.onerror = () => {
      // onclose follows and schedules the retry.
    };
  }

  retry() {
    if (this.closed) return;
    clearTimeout(this.timer);
    this.timer = setTimeout(() => this.connect(), this.backoffMs);
    this.backoffMs = Math.min(this.backoffMs * 2, 5000);
  }
}
