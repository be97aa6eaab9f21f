// The page's live camera (docs/architecture.md §10): getUserMedia's picture in a <video>, a
// WebSocket to /api/v1/live, a LiveStart with the picture's size and the form's parameters,
// then a JPEG per new video frame while the server keeps up (FrameWindow), stamped with its
// capture time on the Unix clock. The socket carries the session's stream back, as a viewer's
// does. stop() ends the camera and sends LiveEnd; the socket stays open until the session has
// finished, so the page sees its final status.
import { withToken } from './api';
import { FrameWindow } from './live_window';
import { decodeServerMessage, proto, type ServerMessage } from './protocol';

export interface LiveStartParameters {
  name?: string;
  calibration?: string;
  model?: string;
  classes?: string;
}

export interface LiveHandlers {
  message: (m: ServerMessage) => Promise<void> | void;
  /** What the camera is doing, in words, and how many frames went and came back. */
  progress: (state: string, sent: number, tracked: number, latencyMs: number | null) => void;
  ended: (reason: string) => void;
}

interface FrameMetadata {
  captureTime?: number;
}
type VideoWithFrames = HTMLVideoElement & {
  requestVideoFrameCallback?: (cb: (now: number, metadata: FrameMetadata) => void) => number;
};

/** Unix seconds of a time on the page's performance clock (ms). */
const unixSeconds = (performanceMs: number) => (performance.timeOrigin + performanceMs) / 1000;

export class LiveCamera {
  private readonly window = new FrameWindow(2);
  private readonly canvas = document.createElement('canvas');
  private sent = 0;
  private tracked = 0;
  private latencyMs: number | null = null;
  private sending = true;
  private chain: Promise<void> = Promise.resolve();

  private constructor(
    private readonly video: VideoWithFrames,
    private readonly media: MediaStream,
    private readonly socket: WebSocket,
    private readonly handlers: LiveHandlers,
  ) {}

  /** Asks for the camera, opens the live socket and starts sending; throws with the reason. */
  static async start(video: HTMLVideoElement, parameters: LiveStartParameters, handlers: LiveHandlers): Promise<LiveCamera> {
    if (!navigator.mediaDevices?.getUserMedia)
      throw new Error('this page cannot use a camera: browsers allow it only on https:// or localhost');
    const media = await navigator.mediaDevices.getUserMedia({ video: { width: { ideal: 640 }, height: { ideal: 480 } }, audio: false });
    video.srcObject = media;
    video.muted = true;
    await video.play();
    const scheme = window.location.protocol === 'https:' ? 'wss:' : 'ws:';
    const socket = new WebSocket(withToken(`${scheme}//${window.location.host}/api/v1/live`));
    socket.binaryType = 'arraybuffer';
    await new Promise<void>((resolve, reject) => {
      socket.onopen = () => resolve();
      socket.onerror = () => reject(new Error('the server refused the live camera'));
    });
    const camera = new LiveCamera(video, media, socket, handlers);
    const settings = media.getVideoTracks()[0]?.getSettings() ?? {};
    camera.send({
      liveStart: {
        name: parameters.name || 'live camera',
        width: video.videoWidth,
        height: video.videoHeight,
        calibration: parameters.calibration ?? '',
        model: parameters.model ?? '',
        classes: parameters.classes ?? '',
        fps: settings.frameRate ?? 0,
      },
    });
    camera.listen();
    camera.nextFrame();
    return camera;
  }

  /** Stops the camera and ends the stream; the session then finishes with what it got. */
  stop(): void {
    if (!this.sending) return;
    this.sending = false;
    for (const track of this.media.getTracks()) track.stop();
    this.video.srcObject = null;
    if (this.socket.readyState === WebSocket.OPEN) this.send({ liveEnd: {} });
    this.report('stopped: the session maps what it got');
  }

  private send(message: ConstructorParameters<typeof proto.ClientMessage>[0]): void {
    this.socket.send(proto.ClientMessage.encode(proto.ClientMessage.create(message)).finish());
  }

  private report(state: string): void {
    this.handlers.progress(state, this.sent, this.tracked, this.latencyMs);
  }

  private listen(): void {
    this.socket.onmessage = (event: MessageEvent<ArrayBuffer>) => {
      const m = decodeServerMessage(new Uint8Array(event.data));
      // Any frame through the tracker frees the window, one still initialising too.
      if (m.tracked) {
        const t = m.tracked.tS ?? 0;
        this.window.tracked(t);
        if (m.tracked.hasPose) {
          this.tracked += 1;
          this.latencyMs = Date.now() - t * 1000;
        }
      }
      this.chain = this.chain.then(() => this.handlers.message(m)).catch((e) => console.error('live message failed', e));
      const state = m.status?.state;
      if (state === proto.SessionStatus.State.DONE || state === proto.SessionStatus.State.FAILED) this.socket.close();
    };
    this.socket.onclose = (event) => {
      this.stop();
      this.handlers.ended(event.reason || 'the live stream ended');
    };
  }

  // One frame per new video frame, while fewer than the window's limit are on their way.
  private nextFrame(): void {
    if (!this.sending) return;
    const onFrame = (now: number, metadata: FrameMetadata) => {
      void this.grab(metadata.captureTime ?? now).finally(() => this.nextFrame());
    };
    if (this.video.requestVideoFrameCallback) this.video.requestVideoFrameCallback(onFrame);
    else window.setTimeout(() => onFrame(performance.now(), {}), 33);
  }

  private async grab(capturedAt: number): Promise<void> {
    const captureS = unixSeconds(capturedAt);
    if (!this.sending || this.socket.readyState !== WebSocket.OPEN || !this.window.canSend(captureS)) return;
    const { videoWidth: width, videoHeight: height } = this.video;
    this.canvas.width = width;
    this.canvas.height = height;
    this.canvas.getContext('2d')!.drawImage(this.video, 0, 0, width, height);
    const blob = await new Promise<Blob | null>((resolve) => this.canvas.toBlob(resolve, 'image/jpeg', 0.95));
    if (!blob || !this.sending) return;
    this.window.sent(captureS);
    this.send({ liveFrame: { sequence: this.sent, captureS, jpeg: new Uint8Array(await blob.arrayBuffer()) } });
    this.sent += 1;
    this.report('sending');
  }
}
