// The viewer: sessions, uploads, a live camera, and the live map of the selected session.
import { listModels, listSessions, sessionStatus, type SessionSummary, uploadVideo, withToken } from './api';
import { calibrationParameter } from './calibration';
import { type ColorMode, unpackRgb } from './colors';
import { DracoClient } from './draco_client';
import { LiveCamera } from './live_camera';
import { describeDevice, fetchHealth } from './health';
import { layerIndex, MapModel } from './map_model';
import { MapView } from './map_view';
import { type ServerMessage, STATE_NAMES, toNumber } from './protocol';
import { sim3ToMatrix } from './sim3';
import { SessionStream } from './stream';

function byId<T extends HTMLElement>(id: string): T {
  const element = document.getElementById(id);
  if (!element) throw new Error(`page is missing #${id}`);
  return element as T;
}
function byTestId(id: string): HTMLElement {
  const element = document.querySelector<HTMLElement>(`[data-testid="${id}"]`);
  if (!element) throw new Error(`page is missing [data-testid="${id}"]`);
  return element;
}

const model = new MapModel();
const view = new MapView(byId<HTMLCanvasElement>('map-canvas'), model);
const draco = new DracoClient();
let stream: SessionStream | null = null;
let selected: string | null = null;
let live: { camera: LiveCamera | null; session: string | null } = { camera: null, session: null };
let previewUrls: string[] = [];

async function showHealth(): Promise<void> {
  const state = byTestId('server-state');
  try {
    const health = await fetchHealth();
    state.textContent = health.status;
    state.classList.toggle('error', health.status !== 'ok');
    byTestId('server-version').textContent = health.version;
    byTestId('server-device').textContent = describeDevice(health);
  } catch (error) {
    state.textContent = `unreachable (${error instanceof Error ? error.message : String(error)})`;
    state.classList.add('error');
  }
}

// ---- the map of the selected session ----

function updateCounts(): void {
  byId('point-count').textContent = String(model.visiblePoints(view.layer()));
  byId('dynamic-count').textContent = model.dynamicPoints().toLocaleString('en');
  const counts = model.counts(view.layer());
  const legend = byId('legend');
  legend.replaceChildren(
    ...model.classes.map((c, i) => {
      const li = document.createElement('li');
      li.dataset.testid = 'legend-class';
      li.dataset.class = String(i);
      li.dataset.count = String(counts[i] ?? 0);
      li.classList.toggle('off', model.hidden.has(i));
      li.title = 'show or hide this class';
      const swatch = document.createElement('span');
      swatch.className = 'swatch';
      swatch.style.background = `rgb(${c.rgb.join(',')})`;
      const name = document.createElement('span');
      name.textContent = c.name;
      const count = document.createElement('span');
      count.className = 'count';
      count.textContent = (counts[i] ?? 0).toLocaleString('en');
      li.append(swatch, name, count);
      li.onclick = () => {
        if (model.hidden.has(i)) model.hidden.delete(i);
        else model.hidden.add(i);
        view.updateHidden();
        updateCounts();
      };
      return li;
    }),
  );
}

function showStatus(s: NonNullable<ServerMessage['status']>): void {
  const state = STATE_NAMES[s.state ?? 0] ?? 'unknown';
  byId('session-state').textContent = state;
  const read = toNumber(s.framesRead), total = toNumber(s.framesTotal);
  byId('frames').textContent = total > 0 ? `${read} / ${total}` : String(read);
  byId<HTMLProgressElement>('session-progress').value = state === 'done' ? 1 : total > 0 ? read / total : 0;
  byId('keyframes').textContent = String(s.keyframes ?? 0);
  byId('rates').textContent = (s.rates ?? []).map((r) => `${r.stage} ${(r.fps ?? 0).toFixed(1)} fps`).join(' · ');
  byId('calibration').textContent = s.calibration ? `Camera ${s.calibration}` : '';
  byId('warnings').replaceChildren(
    ...(s.warnings ?? []).map((w) => Object.assign(document.createElement('li'), { textContent: w })),
  );
  byId('session-error').textContent = s.error ?? '';
  if (state === 'done' && selected) void refreshDownloads(selected);
}

async function handleMessage(m: ServerMessage): Promise<void> {
  if (m.hello) {
    model.classes = (m.hello.classes ?? []).map((c) => ({ name: c.name ?? '', rgb: unpackRgb(c.rgb ?? 0) }));
    if (model.classes.length) view.setPalette(model.classes.map((c) => c.rgb));
    updateCounts();
  } else if (m.status) {
    showStatus(m.status);
  } else if (m.chunk) {
    const decoded = await draco.decode(m.chunk.draco ?? new Uint8Array());
    const chunk = model.addChunk(
      m.chunk.keyframeId ?? 0,
      decoded,
      sim3ToMatrix(m.chunk.worldFromKeyframe ?? {}),
      m.chunk.revision ?? 0,
      m.chunk.provisional ?? false,
    );
    view.updateChunk(chunk);
    updateCounts();
  } else if (m.labels) {
    const chunk = model.applyLabels(
      m.labels.keyframeId ?? 0,
      layerIndex(m.labels.layer ?? 1),
      m.labels.labels ?? new Uint8Array(),
      m.labels.confidences ?? new Uint8Array(),
      m.labels.revision ?? 0,
    );
    if (chunk) view.updateChunk(chunk);
    updateCounts();
  } else if (m.poses) {
    const moved = model.applyPoses(
      (m.poses.keyframes ?? []).map((k) => ({ keyframe: k.keyframeId ?? 0, pose: sim3ToMatrix(k.worldFromKeyframe ?? {}) })),
    );
    view.moveChunks(moved);
  } else if (m.preview) {
    for (const url of previewUrls) URL.revokeObjectURL(url);
    const type = m.preview.mimeType || 'image/jpeg';
    previewUrls = [m.preview.image, m.preview.segmentation].map((bytes) =>
      URL.createObjectURL(new Blob([(bytes ?? new Uint8Array()).slice()], { type })),
    );
    byId<HTMLImageElement>('preview-image').src = previewUrls[0];
    byId<HTMLImageElement>('preview-segmentation').src = previewUrls[1];
  } else if (m.reset) {
    model.reset();
    view.clear();
    updateCounts();
  } else if (m.error) {
    byId('session-error').textContent = `${m.error.code}: ${m.error.message}`;
  }
}

async function refreshDownloads(id: string): Promise<void> {
  const s: SessionSummary = await sessionStatus(id).catch(() => null as unknown as SessionSummary);
  if (!s) return;
  const link = (element: string, file: string) => {
    const a = byId<HTMLAnchorElement>(element);
    if (s.files?.[file]) {
      a.href = withToken(s.files[file]);
      a.download = `${id}-${file}`;
    } else a.removeAttribute('href');
  };
  link('download-ply', 'map.ply');
  link('download-drc', 'map.drc');
  link('download-mcap', 'map.mcap');
  link('download-trajectory', 'trajectory.txt');
}

// Shows session `id`; its messages come from its stream, or (`fromLive`) from the live camera's
// own socket.
function select(id: string, name: string, fromLive = false): void {
  if (selected === id) return;
  selected = id;
  stream?.close();
  stream = null;
  model.reset();
  model.hidden.clear();
  view.clear();
  view.updateHidden();
  updateCounts();
  byId('session-name').textContent = name;
  byId('session-state').textContent = '…';
  for (const a of ['download-ply', 'download-drc', 'download-mcap', 'download-trajectory']) byId(a).removeAttribute('href');
  void refreshDownloads(id);
  if (fromLive) return void refreshSessions();
  stream = new SessionStream(id, {
    message: handleMessage,
    connection: (state, reason) => {
      byId('stream-state').textContent = state === 'open' ? '' : `(stream ${state}${reason ? `: ${reason}` : ''})`;
    },
  });
  void refreshSessions();
}

async function refreshSessions(): Promise<void> {
  let sessions: SessionSummary[] = [];
  try {
    sessions = await listSessions();
  } catch (error) {
    byId('sessions').textContent = error instanceof Error ? error.message : String(error);
    return;
  }
  byId('sessions').replaceChildren(
    ...sessions
      .slice()
      .reverse()
      .map((s) => {
        const li = document.createElement('li');
        li.dataset.testid = 'session-item';
        li.dataset.id = s.id;
        li.classList.toggle('selected', s.id === selected);
        li.append(
          Object.assign(document.createElement('span'), { textContent: s.name }),
          Object.assign(document.createElement('span'), { textContent: s.state, className: 'muted' }),
        );
        li.onclick = () => select(s.id, s.name);
        return li;
      }),
  );
  if (!selected && sessions.length) {
    const newest = sessions[sessions.length - 1];
    select(newest.id, newest.name);
  }
}

// ---- upload ----

function numberField(id: string): number | undefined {
  const v = byId<HTMLInputElement>(id).value;
  return v === '' ? undefined : Number(v);
}

// The form's calibration, or null (with the reason shown) when it is incomplete.
function formCalibration(message: HTMLElement): string | undefined | null {
  try {
    return calibrationParameter({
      preset: byId<HTMLSelectElement>('calib-preset').value,
      width: numberField('calib-width'),
      height: numberField('calib-height'),
      fx: numberField('calib-fx'),
      fy: numberField('calib-fy'),
      cx: numberField('calib-cx'),
      cy: numberField('calib-cy'),
    });
  } catch (error) {
    message.textContent = error instanceof Error ? error.message : String(error);
    message.classList.add('error');
    return null;
  }
}

async function upload(file: File): Promise<void> {
  const message = byId('upload-message');
  const bar = byId<HTMLProgressElement>('upload-progress');
  message.classList.remove('error');
  const calibration = formCalibration(message);
  if (calibration === null) return;
  bar.hidden = false;
  bar.value = 0;
  message.textContent = `uploading ${file.name}…`;
  try {
    const session = await uploadVideo(
      file,
      {
        name: file.name,
        calibration,
        classes: byId<HTMLSelectElement>('classes').value,
        model: byId<HTMLSelectElement>('model').value,
      },
      (f) => {
        bar.value = f;
        message.textContent = `uploading ${file.name}: ${Math.round(f * 100)} %`;
      },
    );
    bar.value = 1;
    message.textContent = `${file.name}: session ${session.id} ${session.state}`;
    select(session.id, session.name);
  } catch (error) {
    message.textContent = error instanceof Error ? error.message : String(error);
    message.classList.add('error');
  }
}

// ---- the live camera ----

async function startLive(): Promise<void> {
  const message = byId('upload-message');
  message.classList.remove('error');
  const calibration = formCalibration(message);
  if (calibration === null || live.camera) return;
  const video = byId<HTMLVideoElement>('live-video');
  const status = byId('live-status');
  byId('live-start').hidden = true;
  byId('live-stop').hidden = false;
  video.hidden = false;
  status.textContent = 'starting the camera…';
  try {
    live = { camera: null, session: null };
    live.camera = await LiveCamera.start(
      video,
      { calibration, classes: byId<HTMLSelectElement>('classes').value, model: byId<HTMLSelectElement>('model').value },
      {
        message: async (m) => {
          if (m.hello?.sessionId && !live.session) {
            live.session = m.hello.sessionId;
            select(live.session, 'live camera', true);
          }
          // The map shown is the live one until the user picks another session.
          if (live.session && selected === live.session) await handleMessage(m);
        },
        progress: (state, sent, tracked, latencyMs) => {
          status.textContent = `${state}: ${sent} frames sent, ${tracked} tracked` +
            (latencyMs === null ? '' : `, pose ${Math.round(latencyMs)} ms after capture`);
        },
        ended: (reason) => endLive(reason),
      },
    );
  } catch (error) {
    endLive(error instanceof Error ? error.message : String(error));
    message.textContent = status.textContent;
    message.classList.add('error');
  }
}

function endLive(reason: string): void {
  live.camera?.stop();
  live.camera = null;
  byId('live-start').hidden = false;
  byId('live-stop').hidden = true;
  byId('live-video').hidden = true;
  byId('live-status').textContent = reason;
  void refreshSessions();
}

function setUpControls(): void {
  byId('live-start').onclick = () => void startLive();
  byId('live-stop').onclick = () => live.camera?.stop();
  const input = byId<HTMLInputElement>('upload-input');
  input.onchange = () => {
    const file = input.files?.[0];
    if (file) void upload(file);
    input.value = '';
  };
  const zone = byId('drop-zone');
  zone.ondragover = (e) => {
    e.preventDefault();
    zone.classList.add('over');
  };
  zone.ondragleave = () => zone.classList.remove('over');
  zone.ondrop = (e) => {
    e.preventDefault();
    zone.classList.remove('over');
    const file = e.dataTransfer?.files?.[0];
    if (file) void upload(file);
  };
  const preset = byId<HTMLSelectElement>('calib-preset');
  preset.onchange = () => (byId('calib-manual').hidden = preset.value !== 'manual');
  const mode = byId<HTMLSelectElement>('color-mode');
  mode.onchange = () => {
    view.setMode(mode.value as ColorMode);
    updateCounts();
  };
  const size = byId<HTMLInputElement>('point-size');
  size.oninput = () => view.setPointSize(Number(size.value) / 1000);
  view.setPointSize(Number(size.value) / 1000);
  byId<HTMLInputElement>('follow').onchange = (e) => view.setFollow((e.target as HTMLInputElement).checked);
  byId<HTMLInputElement>('show-dynamic').onchange = (e) => {
    model.showDynamic = (e.target as HTMLInputElement).checked;
    view.updateHidden();
    updateCounts();
  };
  byId('fit').onclick = () => view.fit();
}

// For tests and the console: the map and its view.
(window as unknown as { semapViewer: unknown }).semapViewer = { model, view };

// The model choice: what the server has, its default first; unusable ones say why.
async function showModels(): Promise<void> {
  const select = byId<HTMLSelectElement>('model');
  try {
    const { default: fallback, models } = await listModels();
    select.options[0].textContent = `default (${fallback})`;
    for (const m of models) {
      const option = new Option(m.usable ? `${m.name} (${m.class_set}, ${m.input})` : `${m.name}: unusable`, m.name);
      option.disabled = !m.usable;
      if (m.error) option.title = m.error;
      select.add(option);
    }
  } catch {
    /* an old server or no token yet: the default stays the only choice */
  }
}

setUpControls();
void showModels();
void showHealth();
void refreshSessions();
window.setInterval(() => void refreshSessions(), 3000);
