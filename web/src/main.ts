// The viewer's entry point. For now it shows the server's health; the map view, uploads and
// the live stream arrive with the viewer work (three.js, WebSocket, Draco in a worker).
import { describeDevice, fetchHealth } from './health';

function field(id: string): HTMLElement {
  const element = document.querySelector<HTMLElement>(`[data-testid="${id}"]`);
  if (!element) throw new Error(`page is missing [data-testid="${id}"]`);
  return element;
}

async function showHealth(): Promise<void> {
  const state = field('server-state');
  try {
    const health = await fetchHealth();
    state.textContent = health.status;
    state.classList.toggle('error', health.status !== 'ok');
    field('server-version').textContent = health.version;
    field('server-device').textContent = describeDevice(health);
  } catch (error) {
    state.textContent = `unreachable (${error instanceof Error ? error.message : String(error)})`;
    state.classList.add('error');
  }
}

void showHealth();
