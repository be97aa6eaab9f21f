// The wire protocol (proto/semap.proto) as generated static code, and the few conversions
// the viewer needs from it.
import { semap } from './generated/semap.js';

export const proto = semap.proto;
export type ServerMessage = semap.proto.ServerMessage;

export function decodeServerMessage(bytes: Uint8Array): ServerMessage {
  return proto.ServerMessage.decode(bytes);
}

/** A protobuf 64-bit integer (a number, or a Long object) as a number. */
export function toNumber(value: unknown): number {
  if (typeof value === 'number') return value;
  if (value && typeof (value as { toNumber?: () => number }).toNumber === 'function')
    return (value as { toNumber: () => number }).toNumber();
  return Number(value ?? 0);
}

export const STATE_NAMES: Record<number, string> = {
  0: 'unknown',
  1: 'queued',
  2: 'running',
  3: 'done',
  4: 'failed',
  5: 'interrupted',
};
