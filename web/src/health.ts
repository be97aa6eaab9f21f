// Reads GET /healthz: the server's version and the Vulkan device it computes on.

export interface Health {
  status: string;
  version: string;
  vulkan_device: string | null;
  vulkan?: { name?: string; type?: string; driver?: string; error?: string };
}

/** Parses a /healthz body; throws with a readable message when it is not what we expect. */
export function parseHealth(body: unknown): Health {
  if (typeof body !== 'object' || body === null) throw new Error('health: not a JSON object');
  const h = body as Record<string, unknown>;
  if (typeof h.status !== 'string') throw new Error('health: no "status"');
  if (typeof h.version !== 'string') throw new Error('health: no "version"');
  const device = h.vulkan_device;
  if (device !== null && typeof device !== 'string') throw new Error('health: bad "vulkan_device"');
  return h as unknown as Health;
}

/** One line for people: "llvmpipe (LLVM 15.0.6, 256 bits) — cpu" or the reason there is none. */
export function describeDevice(health: Health): string {
  if (health.vulkan_device === null) {
    return `no Vulkan device${health.vulkan?.error ? `: ${health.vulkan.error}` : ''}`;
  }
  const type = health.vulkan?.type;
  return type ? `${health.vulkan_device} — ${type}` : health.vulkan_device;
}

export async function fetchHealth(base = ''): Promise<Health> {
  const response = await fetch(`${base}/healthz`, { cache: 'no-store' });
  const body: unknown = await response.json();
  return parseHealth(body);
}
