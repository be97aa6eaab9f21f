// The viewer's live camera in real headless Chromium against a real `semap serve`: Chromium's
// fake camera plays a synthetic drive (a .y4m made from its frames) into getUserMedia; the page
// starts a live session with intrinsics typed into the form, the map must grow while frames are
// still being sent, and after the drive Stop ends it. The session must finish done with its
// snapshots and recording, and its trajectory's ATE against the drive's ground truth (frames
// matched by picture: the fake camera starts and loops where it likes) must be within 1.5x of
// the same drive mapped from its video file.
// Usage: node live_camera_test.mjs PATH/TO/semap PATH/TO/web/dist
import { execFileSync } from 'node:child_process';
import { mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

import { chromium } from 'playwright-core';

import { startServer, stopServer } from '../support/semap_server.mjs';

const [semap, web] = process.argv.slice(2);
if (!semap || !web) throw new Error('usage: live_camera_test.mjs SEMAP WEB_DIST');
const here = dirname(fileURLToPath(import.meta.url));
const liveTrajectory = join(here, '..', '..', '..', 'tests', 'integration', 'live_trajectory.py');
const tmp = mkdtempSync(join(tmpdir(), 'semap-live-camera-'));
// The camera plays FRAMES at FPS; the page sends for SEND_S from its first frame, short of
// the loop back to the start (the fake camera starts playing before the page sends).
const FRAMES = 200, FPS = 15, SEND_S = 9;
let failures = 0;
const check = (ok, what) => {
  console.log(`${ok ? 'PASS' : 'FAIL'}: ${what}`);
  if (!ok) failures += 1;
};
const text = (page, id) => page.textContent(`[data-testid="${id}"]`);
const shownPoints = async (page) => Number(await text(page, 'point-count'));

let browser, server;
try {
  const sequence = join(tmp, 'drive');
  execFileSync(semap, ['synth', '--scene', 'outdoor', '--trajectory', 'driving', '--frames', String(FRAMES),
    '--width', '320', '--height', '240', '--seed', '1', '-o', sequence, '-q'], { stdio: 'ignore' });
  const camera = join(tmp, 'drive.y4m');
  execFileSync('ffmpeg', ['-loglevel', 'error', '-framerate', String(FPS), '-i', join(sequence, 'rgb', '%06d.png'),
    '-pix_fmt', 'yuv420p', '-f', 'yuv4mpegpipe', camera]);
  execFileSync(semap, ['slam', join(sequence, 'video.mp4'), '-o', join(tmp, 'file')], { stdio: 'ignore' });
  const fileAte = JSON.parse(execFileSync(semap, ['eval', 'traj', '--gt', join(sequence, 'groundtruth.txt'), '--est',
    join(tmp, 'file', 'trajectory.txt'), '--align', 'sim3', '--json', '-'], { encoding: 'utf8' })).ate_rmse_m;

  let port;
  ({ server, port } = await startServer(semap, ['--port', '0', '--data', join(tmp, 'data'), '--web', web, '--no-demo']));
  browser = await chromium.launch({
    executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium',
    args: ['--no-sandbox', '--use-gl=angle', '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
      '--use-fake-device-for-media-stream', '--use-fake-ui-for-media-stream', `--use-file-for-fake-video-capture=${camera}`],
  });
  const context = await browser.newContext({ viewport: { width: 1280, height: 800 } });
  await context.grantPermissions(['camera']);
  const page = await context.newPage();
  const errors = [];
  page.on('pageerror', (e) => errors.push(String(e)));
  page.on('console', (m) => m.type() === 'error' && errors.push(m.text()));
  await page.goto(`http://127.0.0.1:${port}/`);

  const calib = JSON.parse(readFileSync(join(sequence, 'calib.json'), 'utf8'));
  await page.selectOption('[data-testid="calib-preset"]', 'manual');
  for (const k of ['width', 'height', 'fx', 'fy', 'cx', 'cy']) await page.fill(`[data-testid="calib-${k}"]`, String(calib[k]));
  await page.click('[data-testid="live-start"]');
  await page.waitForFunction(() => document.querySelector('[data-testid="live-status"]')?.textContent?.startsWith('sending'),
    null, { timeout: 30000 });
  const started = Date.now();
  check(await page.isVisible('[data-testid="live-video"]'), 'the camera picture is shown');
  // The map grows while the camera is still sending.
  await page.waitForFunction(() => Number(document.querySelector('[data-testid="point-count"]')?.textContent) > 0, null,
    { timeout: 30000 });
  const early = await shownPoints(page);
  await page.waitForFunction((n) => Number(document.querySelector('[data-testid="point-count"]')?.textContent) > n, early,
    { timeout: 30000 });
  const later = await shownPoints(page);
  const stillSending = (await text(page, 'live-status')).startsWith('sending');
  check(stillSending && later > early, `the map grows while frames still come (${early} then ${later} points)`);
  await page.waitForTimeout(Math.max(0, SEND_S * 1000 - (Date.now() - started)));
  await page.click('[data-testid="live-stop"]');
  const status = await text(page, 'live-status');
  await page.waitForFunction(() => document.querySelector('[data-testid="session-state"]')?.textContent === 'done', null,
    { timeout: 180000 });
  check(true, `the session finished done in the page (${status})`);
  // The page shows the final status before the socket's close handshake ends the camera.
  const cameraOff = await page.waitForFunction(() => document.querySelector('[data-testid="live-video"]')?.hidden &&
    !document.querySelector('[data-testid="live-start"]')?.hidden, null, { timeout: 10000 }).then(() => true, () => false);
  check(cameraOff, 'the camera is off and can start again');

  const { sessions } = await (await fetch(`http://127.0.0.1:${port}/api/v1/sessions`)).json();
  const session = sessions[sessions.length - 1];
  check(session.live && session.state === 'done', `the session is a finished live one (${session.name})`);
  for (const file of ['map.ply', 'map.drc', 'map.mcap', 'trajectory.txt', 'report.json', 'live.avi'])
    check(Boolean(session.files[file]), `it has ${file}`);
  check(session.parameters.calibration === 'json', 'the form sent the intrinsics as calib.json');
  check(session.latency_ms?.pose?.samples > 0 && session.latency_ms?.keyframe?.samples > 0,
    `latencies from capture: pose ${session.latency_ms?.pose?.median_ms?.toFixed(0)} ms, keyframe ` +
      `${session.latency_ms?.keyframe?.median_ms?.toFixed(0)} ms (median)`);
  await page.waitForFunction(() => document.querySelector('[data-testid="download-ply"]')?.hasAttribute('href'), null,
    { timeout: 10000 });
  const ate = JSON.parse(execFileSync('/usr/bin/python3', [liveTrajectory, semap, join(tmp, 'data', 'sessions', session.id),
    sequence, '--by-image'], { encoding: 'utf8' }));
  check(ate.pairs >= (SEND_S * FPS) / 3, `${ate.pairs} frames with a pose (${session.frames_dropped ?? 0} dropped)`);
  check(ate.sequence_in_order, 'the frames recorded are the drive in order (the fake camera did not loop)');
  check(ate.ate_rmse_m <= 1.5 * fileAte,
    `ATE live ${(ate.ate_rmse_m * 100).toFixed(2)} cm within 1.5x of the file's ${(fileAte * 100).toFixed(2)} cm`);
  check(errors.length === 0, `no errors on the page${errors.length ? ': ' + errors.join(' | ') : ''}`);
} catch (error) {
  check(false, String(error?.stack ?? error));
} finally {
  await browser?.close();
  if (server) await stopServer(server).catch(() => {});
  rmSync(tmp, { recursive: true, force: true });
}
console.log(failures ? `${failures} failed` : 'all passed');
process.exit(failures ? 1 : 0);
