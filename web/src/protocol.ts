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

/**
 * Session states by number, named as the API's JSON names them: the protocol's
 * SessionStatus.State in lower case (the server's store/session_state.h holds its names to the
 * same), the unset state 'unknown'.
 */
export const STATE_NAMES: Record<number, string> = Object.fromEntries(
  Object.entries(proto.SessionStatus.State).map(([name, n]) => [n, name === 'STATE_UNSPECIFIED' ? 'unknown' : name.toLowerCase()]),
);
