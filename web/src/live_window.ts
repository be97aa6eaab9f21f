// How many camera frames a live page has on their way (docs/architecture.md §10): a frame is
// on its way from when it is sent until the server reports a frame captured at or after it as
// tracked (a frame it dropped is never reported, so one acknowledgement covers every earlier
// frame), or until it is too old to wait for. The page sends a new frame only while fewer than
// `limit` are on their way: it sends at the rate the server keeps up with.

export class FrameWindow {
  private readonly inFlight: number[] = []; // capture times (s), oldest first

  constructor(
    private readonly limit = 2,
    private readonly giveUpS = 2,
  ) {}

  /** Whether a frame may be sent now (`nowS` on the capture clock). */
  canSend(nowS: number): boolean {
    while (this.inFlight.length && nowS - this.inFlight[0] > this.giveUpS) this.inFlight.shift();
    return this.inFlight.length < this.limit;
  }

  sent(captureS: number): void {
    this.inFlight.push(captureS);
  }

  /** The server tracked the frame captured at `captureS`: it and every earlier one are done. */
  tracked(captureS: number): void {
    while (this.inFlight.length && this.inFlight[0] <= captureS + 1e-6) this.inFlight.shift();
  }

  get waiting(): number {
    return this.inFlight.length;
  }
}
