// A session's live stream: a WebSocket to /api/v1/sessions/{id}/stream that reconnects after
// a dropped connection (with back-off) and hands each decoded ServerMessage on, strictly in
// order even though chunk decoding is asynchronous.
import { withToken } from './api';
import { decodeServerMessage, type ServerMessage } from './protocol';

export interface StreamHandlers {
  message: (m: ServerMessage) => Promise<void> | void;
  connection: (state: 'connecting' | 'open' | 'closed', reason?: string) => void;
}

export class SessionStream {
  private socket: WebSocket | null = null;
  private chain: Promise<void> = Promise.resolve();
  private retryMs = 500;
  private stopped = false;
  private timer: number | undefined;

  constructor(private readonly sessionId: string, private readonly handlers: StreamHandlers) {
    this.connect();
  }

  close(): void {
    this.stopped = true;
    window.clearTimeout(this.timer);
    this.socket?.close();
  }

  private connect(): void {
    const scheme = window.location.protocol === 'https:' ? 'wss:' : 'ws:';
    const url = withToken(`${scheme}//${window.location.host}/api/v1/sessions/${encodeURIComponent(this.sessionId)}/stream`);
    this.handlers.connection('connecting');
    const socket = new WebSocket(url);
    socket.binaryType = 'arraybuffer';
    this.socket = socket;
    socket.onopen = () => {
      this.retryMs = 500;
      this.handlers.connection('open');
    };
    socket.onmessage = (event: MessageEvent<ArrayBuffer>) => {
      const bytes = new Uint8Array(event.data);
      this.chain = this.chain
        .then(() => this.handlers.message(decodeServerMessage(bytes)))
        .catch((error) => console.error('stream message failed', error));
    };
    socket.onclose = (event) => {
      if (this.socket !== socket) return;
      this.handlers.connection('closed', event.reason || undefined);
      if (this.stopped) return;
      // The server sends the whole current map again on reconnect; what is shown stays meanwhile.
      this.timer = window.setTimeout(() => this.connect(), this.retryMs);
      this.retryMs = Math.min(this.retryMs * 2, 5000);
    };
  }
}
