// The main thread's side of the Draco worker: decode(bytes) -> the chunk's attributes.
import type { DecodedChunk } from './map_model';

export class DracoClient {
  private readonly worker = new Worker(new URL('./draco_worker.ts', import.meta.url));
  private readonly pending = new Map<number, { resolve: (c: DecodedChunk) => void; reject: (e: Error) => void }>();
  private next = 0;

  constructor() {
    this.worker.onmessage = (event: MessageEvent<{ id: number; chunk?: DecodedChunk; error?: string }>) => {
      const waiting = this.pending.get(event.data.id);
      if (!waiting) return;
      this.pending.delete(event.data.id);
      if (event.data.chunk) waiting.resolve(event.data.chunk);
      else waiting.reject(new Error(event.data.error ?? 'draco: decoding failed'));
    };
    this.worker.onerror = (event) => {
      for (const w of this.pending.values()) w.reject(new Error(`draco worker: ${event.message}`));
      this.pending.clear();
    };
  }

  decode(bytes: Uint8Array): Promise<DecodedChunk> {
    const id = this.next++;
    return new Promise((resolve, reject) => {
      this.pending.set(id, { resolve, reject });
      const copy = bytes.slice(); // transferable, and independent of the message's buffer
      this.worker.postMessage({ id, bytes: copy }, [copy.buffer]);
    });
  }
}
