// The viewer in real headless Chromium (Playwright) against a real `semap serve` started here:
// upload a synthetic video through the page with intrinsics typed into the form, watch the
// session reach done, and check that the page shows the server's point count, that the canvas
// is not blank in each colour mode, and that hiding a class removes exactly its points. Then
// drop the stream (the server restarts) and check that the map is still there and whole.
// The page is also reloaded mid-run (the map must come back and continue), downloads are
// compared with the server's files, and a screenshot in label mode is kept as an artefact.
// Reopened once done, the map must fill the view; following the camera keeps a new keyframe in
// view. Last, a 2 M-point map: thinned while dragged, then refined over short frames (each a
// fraction of one whole-map frame) with clicks handled promptly, and the same as drawn at once.
// Usage: node viewer_test.mjs PATH/TO/semap PATH/TO/web/dist [ARTEFACT_DIR]
import { execFileSync } from 'node:child_process';
import { mkdirSync, mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';

import { chromium } from 'playwright-core';

import { startServer as startSemap, stopServer } from '../support/semap_server.mjs';

const [semap, web, artefacts = join(process.cwd(), 'test-artifacts')] = process.argv.slice(2);
if (!semap || !web) throw new Error('usage: viewer_test.mjs SEMAP WEB_DIST');
const tmp = mkdtempSync(join(tmpdir(), 'semap-viewer-'));
// Long enough after a change for the still view's whole-map frame (the point budget settles after
// 250 ms; a software renderer then needs a few hundred ms for the frame itself).
const SETTLED_MS = 800;
let failures = 0;
const check = (ok, what) => {
  console.log(`${ok ? 'PASS' : 'FAIL'}: ${what}`);
  if (!ok) failures += 1;
};

const startServer = (port = 0) =>
  startSemap(semap, ['--port', String(port), '--data', join(tmp, 'data'), '--web', web, '--no-demo']);

// In the page, before its scripts (and again after every reload): the map canvas's pixels,
// r g b a, read through a 2-D copy (WebGL's own buffer is not readable from here).
function installCanvasReader() {
  window.mapCanvasData = () => {
    const canvas = document.querySelector('[data-testid="map-canvas"]');
    const copy = document.createElement('canvas');
    copy.width = canvas.width;
    copy.height = canvas.height;
    const ctx = copy.getContext('2d');
    ctx.drawImage(canvas, 0, 0);
    return ctx.getImageData(0, 0, copy.width, copy.height).data;
  };
}

// Pixels of the canvas that differ from the background colour.
async function paintedPixels(page) {
  return page.evaluate(() => {
    const data = window.mapCanvasData();
    let painted = 0;
    for (let i = 0; i < data.length; i += 4)
      if (Math.abs(data[i] - 0x14) + Math.abs(data[i + 1] - 0x18) + Math.abs(data[i + 2] - 0x1d) > 24) painted += 1;
    return painted;
  });
}

// The canvas's pixels, r g b a.
const canvasPixels = (page) => page.evaluate(() => Array.from(window.mapCanvasData()));

// The map's projected box as a share of the canvas: the 1st to 99th percentiles of its points'
// projections on each image axis (a stray point does not count), clipped to the canvas.
async function projectedShare(page) {
  return page.evaluate(() => {
    const { model, view } = window.semapViewer;
    const xs = [], ys = [];
    const p = view.camera.position.clone();
    for (const c of model.chunks.values())
      for (let i = 0; i < c.size; i += 5) {
        p.fromArray(c.positions, 3 * i);
        const [x, y, z] = p.toArray();
        const m = c.pose; // column-major world_from_keyframe
        p.set(m[0] * x + m[4] * y + m[8] * z + m[12], m[1] * x + m[5] * y + m[9] * z + m[13], m[2] * x + m[6] * y + m[10] * z + m[14]);
        p.project(view.camera);
        if (Math.abs(p.z) > 1) continue; // behind the camera or past its range
        xs.push(Math.max(-1, Math.min(1, p.x)));
        ys.push(Math.max(-1, Math.min(1, p.y)));
      }
    const span = (v) => {
      v.sort((a, b) => a - b);
      return v.length ? v[Math.floor(0.99 * (v.length - 1))] - v[Math.floor(0.01 * (v.length - 1))] : 0;
    };
    return (span(xs) * span(ys)) / 4;
  });
}

const pointCount = async (page) => Number(await page.textContent('[data-testid="point-count"]'));
const wholeMapDrawn = (page, timeout) =>
  page.waitForFunction(() => window.semapViewer.view.drawnPoints === window.semapViewer.view.totalPoints(), null, { timeout });

let browser, server;
try {
  // Long enough (some 6 s of mapping here) to reload the page while it runs.
  execFileSync(semap, ['synth', '-o', join(tmp, 'room'), '--frames', process.env.SEMAP_VIEWER_FRAMES ?? '300', '--width', '320', '--height', '240',
    '--fov', '62.7', '-q'], { stdio: 'ignore' });
  const calib = JSON.parse(readFileSync(join(tmp, 'room', 'calib.json'), 'utf8'));
  let port;
  ({ server, port } = await startServer());
  browser = await chromium.launch({
    executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium',
    args: ['--no-sandbox', '--use-gl=angle', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
  });
  const page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
  await page.addInitScript(installCanvasReader);
  const errors = [];
  let outage = false; // while the server is away, failed requests are expected
  page.on('pageerror', (e) => errors.push(String(e)));
  page.on('console', (m) => m.type() === 'error' && !outage && errors.push(m.text()));
  page.on('response', (r) => r.status() >= 400 && errors.push(`${r.status()} ${r.url()}`));
  await page.goto(`http://127.0.0.1:${port}/`);
  // The model choice comes from the server: its default first, then every model it has.
  await page.waitForFunction(() => document.querySelectorAll('[data-testid="model"] option').length > 1);
  const models = await page.$$eval('[data-testid="model"] option', (o) => o.map((e) => e.textContent));
  check(models[0].includes('semap-deeplab-camvid') && models.some((m) => m.startsWith('semap-deeplab-camvid (camvid11')),
    `the model list names the default model (${models.join(' | ')})`);

  await page.selectOption('[data-testid="calib-preset"]', 'manual');
  for (const k of ['width', 'height', 'fx', 'fy', 'cx', 'cy']) await page.fill(`[data-testid="calib-${k}"]`, String(calib[k]));
  await page.setInputFiles('[data-testid="upload-input"]', join(tmp, 'room', 'video.mp4'));
  // Reload while it runs: the page picks the newest session again and the map comes back.
  await page.waitForFunction(
    () => Number(document.querySelector('[data-testid="point-count"]')?.textContent) > 0 &&
      document.querySelector('[data-testid="session-state"]')?.textContent === 'running',
    null,
    { timeout: 240000 },
  );
  const before = await pointCount(page);
  await page.reload();
  await page.waitForFunction((n) => Number(document.querySelector('[data-testid="point-count"]')?.textContent) >= n, before, {
    timeout: 60000,
  });
  const midState = await page.textContent('[data-testid="session-state"]');
  check(true, `after a reload mid-run the map came back (${before}+ points, state ${midState})`);
  await page.waitForFunction(() => document.querySelector('[data-testid="session-state"]')?.textContent === 'done', null, {
    timeout: 240000,
  });
  check(true, 'the session reached done in the page');
  const sessions = await (await fetch(`http://127.0.0.1:${port}/api/v1/sessions`)).json();
  const session = sessions.sessions[0];
  check(session.parameters.calibration === 'json', 'the form sent the intrinsics as calib.json');
  check(session.warnings.every((w) => !/field of view/.test(w)), 'no assumed field of view');
  check(/^file .*calib\.json$/.test(session.calibration ?? ''), `the status names the camera (${session.calibration})`);
  const cameraShown = await page.textContent('[data-testid="calibration"]');
  check(cameraShown === `Camera ${session.calibration}`, `the page says which camera mapped it (${cameraShown})`);
  const shown = await pointCount(page);
  check(shown === session.points && shown > 1000, `point count shown ${shown} = server's ${session.points}`);

  for (const mode of ['rgb', 'label', 'crf', 'confidence']) {
    await page.selectOption('[data-testid="color-mode"]', mode);
    await page.waitForTimeout(SETTLED_MS);
    const painted = await paintedPixels(page);
    check(painted > 2000, `canvas painted in mode ${mode} (${painted} pixels)`);
  }

  await page.selectOption('[data-testid="color-mode"]', 'label');
  const legend = await page.$$eval('[data-testid="legend-class"]', (items) =>
    items.map((li) => ({ cls: li.dataset.class, count: Number(li.dataset.count) })),
  );
  const sum = legend.reduce((a, c) => a + c.count, 0);
  check(sum === shown, `legend counts add up to the points (${sum})`);
  const biggest = legend.reduce((a, c) => (c.count > a.count ? c : a));
  await page.click(`[data-testid="legend-class"][data-class="${biggest.cls}"]`);
  const after = await pointCount(page);
  check(after === shown - biggest.count, `hiding class ${biggest.cls} removes its ${biggest.count} points (${after})`);
  await page.click(`[data-testid="legend-class"][data-class="${biggest.cls}"]`);
  check((await pointCount(page)) === shown, 'showing it again brings them back');
  const dynamicCount = await page.evaluate(() => window.semapViewer.model.dynamicPoints());
  const dynamicShown = Number((await page.textContent('[data-testid="dynamic-count"]')).replace(/,/g, ''));
  check(dynamicShown === dynamicCount, `the moving-point count shown (${dynamicShown}) is the stream's`);
  await page.uncheck('[data-testid="show-dynamic"]');
  check((await pointCount(page)) === shown - dynamicCount, `hiding moving points removes their ${dynamicCount}`);
  await page.check('[data-testid="show-dynamic"]');
  check((await pointCount(page)) === shown, 'showing them again brings them back');

  // Each download button gives the server's file: the same length and checksum (computed where
  // the bytes are, so that megabytes do not cross into the test as numbers).
  const checksum = (bytes) => {
    let h = 2166136261;
    for (let i = 0; i < bytes.length; ++i) h = Math.imul(h ^ bytes[i], 16777619) >>> 0;
    return `${bytes.length}/${h}`;
  };
  for (const [id, file] of [['download-ply', 'map.ply'], ['download-drc', 'map.drc'], ['download-mcap', 'map.mcap'],
    ['download-trajectory', 'trajectory.txt']]) {
    const href = await page.getAttribute(`[data-testid="${id}"]`, 'href');
    const fromPage = await page.evaluate(async (url) => {
      const r = await fetch(url);
      if (!r.ok) return null;
      const bytes = new Uint8Array(await r.arrayBuffer()); // the same FNV-1a as `checksum`
      let h = 2166136261;
      for (let i = 0; i < bytes.length; ++i) h = Math.imul(h ^ bytes[i], 16777619) >>> 0;
      return `${bytes.length}/${h}`;
    }, href);
    const direct = checksum(new Uint8Array(await (await fetch(`http://127.0.0.1:${port}/api/v1/sessions/${session.id}/${file}`)).arrayBuffer()));
    check(href?.endsWith(`/${file}`) && fromPage === direct, `the ${file} button gives the server's file (${direct} length/checksum)`);
  }
  await page.selectOption('[data-testid="color-mode"]', 'label');
  await page.waitForTimeout(SETTLED_MS);
  mkdirSync(artefacts, { recursive: true });
  await page.screenshot({ path: join(artefacts, 'viewer-label.png') });
  check(true, `screenshot saved to ${join(artefacts, 'viewer-label.png')}`);

  // A dropped connection: the server goes away and comes back on the same port.
  outage = true;
  await stopServer(server);
  await page.waitForFunction(() => /closed|connecting/.test(document.querySelector('[data-testid="stream-state"]')?.textContent ?? ''));
  check((await pointCount(page)) === shown, 'the map stays while the stream is down');
  ({ server } = await startServer(port));
  await page.waitForFunction(() => document.querySelector('[data-testid="stream-state"]')?.textContent === '', null, {
    timeout: 30000,
  });
  await page.waitForTimeout(1000);
  outage = false;
  check((await pointCount(page)) === shown, 'after reconnecting the map is whole');

  // Opening the finished session anew: the first view frames the map.
  await page.reload();
  await page.waitForFunction((n) => Number(document.querySelector('[data-testid="point-count"]')?.textContent) === n, shown, {
    timeout: 60000,
  });
  await wholeMapDrawn(page, 10000);
  const framed = await projectedShare(page);
  await page.screenshot({ path: join(artefacts, 'viewer-reopened.png') });
  check(framed >= 0.4, `the reopened map fills ${(100 * framed).toFixed(0)} % of the canvas (at least 40 %)`);

  // Follow the camera: a keyframe far from the map comes into view; without it, it would not.
  // A keyframe at `at` ([x, y, z], or x alone on the x axis).
  const farKeyframe = async (id, at) => page.evaluate(([id, at]) => {
    const { model, view } = window.semapViewer;
    const n = 500;
    const [x, y, z] = Array.isArray(at) ? at : [at, 0, 0];
    const c = model.addChunk(id, { positions: new Float32Array(3 * n), rgb: new Uint8Array(3 * n).fill(255),
      label: new Uint8Array(n), confidence: new Uint8Array(n), dynamic: new Uint8Array(n) },
      [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, x, y, z, 1]);
    view.updateChunk(c);
  }, [id, at]);
  const newestInView = () => page.evaluate(() => new Promise((resolve) => requestAnimationFrame(() => {
    const { model, view } = window.semapViewer;
    const newest = model.chunks.get(Math.max(...model.chunks.keys()));
    const p = view.camera.position.clone().set(newest.pose[12], newest.pose[13], newest.pose[14]).project(view.camera);
    resolve(Math.abs(p.x) <= 1 && Math.abs(p.y) <= 1 && Math.abs(p.z) <= 1);
  })));
  await page.check('#follow');
  await farKeyframe(900000, 60);
  check(await newestInView(), 'following the camera, a keyframe 60 m away is in view');
  await page.uncheck('#follow');
  // Not following, a keyframe 60 m behind the view leaves the camera where it is. (Placed
  // behind the camera: along the x axis it could lie in view, depending on the map's shape.)
  const stayed = await page.evaluate(() => window.semapViewer.view.camera.position.toArray());
  const behind = await page.evaluate(() => {
    const { camera } = window.semapViewer.view;
    return camera.position.clone().sub(camera.getWorldDirection(camera.position.clone()).multiplyScalar(60)).toArray();
  });
  await farKeyframe(900001, behind);
  check(!(await newestInView()), 'not following, a keyframe 60 m behind the view is not in it');
  const moved = await page.evaluate(() => window.semapViewer.view.camera.position.toArray());
  check(moved.every((v, i) => Math.abs(v - stayed[i]) < 1e-9), 'not following, the camera stays where it was');
  await page.evaluate(() => {
    const { model, view } = window.semapViewer;
    model.reset();
    view.clear();
  });
  // 2 M points: a whole-map frame with this browser's WebGL (software here, so a floor, not a
  // GPU figure), then a drag with the real mouse, drawn within the point budget, then stillness,
  // which refines the image until the whole map is in it.
  const fullMs = await page.evaluate(() => {
    const { model, view } = window.semapViewer;
    const chunks = 100, n = 20000;
    for (let k = 0; k < chunks; ++k) {
      const positions = new Float32Array(3 * n);
      for (let i = 0; i < 3 * n; ++i) positions[i] = Math.random() * 4 - 2 + (i % 3 === 2 ? 4 : 0);
      const label = new Uint8Array(n).map(() => Math.floor(Math.random() * 5));
      const c = model.addChunk(100000 + k, { positions, rgb: new Uint8Array(3 * n).fill(200), label,
        confidence: new Uint8Array(n).fill(128), dynamic: new Uint8Array(n) }, [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]);
      view.updateChunk(c, false);
    }
    view.timeFrames(1);
    return view.timeFrames(3);
  });
  const total = await page.evaluate(() => window.semapViewer.view.totalPoints());
  await page.evaluate(() => {
    window.frameLog = [];
    const tick = (t) => {
      window.frameLog.push([t, window.semapViewer.view.drawnPoints]);
      if (!window.stopFrameLog) requestAnimationFrame(tick);
    };
    requestAnimationFrame(tick);
  });
  const box = await page.locator('[data-testid="map-canvas"]').boundingBox();
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  await page.mouse.down();
  const dragStart = Date.now();
  for (let i = 0; Date.now() - dragStart < 4000; ++i) {
    await page.mouse.move(box.x + box.width / 2 + 3 * (i % 100), box.y + box.height / 2);
    await page.waitForTimeout(16);
  }
  const moving = await page.evaluate(() => {
    window.stopFrameLog = true;
    const log = window.frameLog.filter(([t]) => t > window.frameLog[0][0] + 1000); // after a second
    const intervals = log.slice(1).map(([t], i) => t - log[i][0]);
    const drawn = log.map(([, d]) => d).sort((a, b) => a - b);
    // The median frame: on a loaded machine a gap between two mouse moves can outlast the
    // settle time, and the view then rightly draws the whole map once.
    return { ms: intervals.reduce((a, b) => a + b, 0) / Math.max(intervals.length, 1),
             drawn: drawn[drawn.length - 1] ?? 0, median: drawn[Math.floor(drawn.length / 2)] ?? 0,
             frames: drawn.length };
  });
  // Let go: frames and clicks on the page while the still view refines.
  await page.evaluate(() => {
    window.refineLog = [];
    window.clickDelays = [];
    document.querySelector('#view-title').addEventListener('click', (e) => window.clickDelays.push(performance.now() - e.timeStamp));
    const tick = (t) => {
      window.refineLog.push([t, window.semapViewer.view.drawnPoints]);
      if (window.semapViewer.view.drawnPoints < window.semapViewer.view.totalPoints()) requestAnimationFrame(tick);
    };
    requestAnimationFrame(tick);
  });
  await page.mouse.up();
  const released = Date.now();
  const title = await page.locator('#view-title').boundingBox();
  while (Date.now() - released < 8000 && (await page.evaluate(() => window.semapViewer.view.drawnPoints)) < total) {
    await page.mouse.click(title.x + 5, title.y + 5);
    await page.waitForTimeout(250);
  }
  await page.evaluate(() => new Promise((resolve) => requestAnimationFrame(resolve)));
  const refining = await page.evaluate(() => {
    const log = window.refineLog;
    const intervals = log.slice(1).map(([t], i) => t - log[i][0]);
    const median = (xs) => [...xs].sort((a, b) => a - b)[Math.floor(xs.length / 2)] ?? 0;
    return { frames: log.length, longest: Math.max(0, ...intervals), medianFrame: median(intervals),
             ms: log[log.length - 1][0] - log[0][0], slowestClick: Math.max(0, ...window.clickDelays),
             medianClick: median(window.clickDelays), clicks: window.clickDelays.length };
  });
  console.log(`refining: whole after ${refining.ms.toFixed(0)} ms over ${refining.frames} frames, the longest ` +
    `${refining.longest.toFixed(0)} ms; ${refining.clicks} clicks, the slowest handled after ${refining.slowestClick.toFixed(0)} ms`);
  // Frames and clicks are judged against the whole-map frame measured in this run, so that a
  // slower or busier machine slows both sides alike: refining must cut the whole frame into
  // slices. One hiccup (a garbage collection) is bounded by the slice, the typical frame by 100 ms.
  const slice = fullMs / 4;
  check(refining.medianFrame <= 100 && refining.longest <= slice,
    `frames stay short while the map refines (median ${refining.medianFrame.toFixed(0)} ms <= 100, ` +
    `longest ${refining.longest.toFixed(0)} ms <= a quarter of a whole frame, ${slice.toFixed(0)} ms)`);
  check(refining.clicks >= 3 && refining.medianClick <= 100 && refining.slowestClick <= slice,
    `clicks handled promptly while it refines (median ${refining.medianClick.toFixed(0)} ms, ` +
    `slowest ${refining.slowestClick.toFixed(0)} ms)`);
  check(refining.ms <= 4 * fullMs, `the whole map is drawn within 4 whole frames' time of letting go ` +
    `(${refining.ms.toFixed(0)} ms, a whole frame ${fullMs.toFixed(0)} ms)`);
  const settled = await page.evaluate(() => window.semapViewer.view.drawnPoints);
  const refined = await canvasPixels(page);
  await page.evaluate(() => window.semapViewer.view.drawWhole());
  const atOnce = await canvasPixels(page);
  let same = 0;
  for (let i = 0; i < atOnce.length; i += 4)
    if (atOnce[i] === refined[i] && atOnce[i + 1] === refined[i + 1] && atOnce[i + 2] === refined[i + 2]) same += 1;
  check(same / (atOnce.length / 4) > 0.99,
    `the refined image is the map drawn at once (${((100 * same) / (atOnce.length / 4)).toFixed(2)} % of pixels the same)`);
  console.log(`${total} points: whole map ${fullMs.toFixed(1)} ms per frame; while dragging ` +
    `${moving.ms.toFixed(1)} ms per frame (${(1000 / moving.ms).toFixed(1)} frames/s) drawing at most ` +
    `${moving.drawn} points, ${moving.median} in the median of ${moving.frames} frames (software WebGL)`);
  if (fullMs > 66)
    check(moving.median < total, `the point budget thins a slow map while it moves (median frame ${moving.median} of ${total})`);
  check(settled === total, `the whole map is drawn once the view is still (${settled} of ${total})`);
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
