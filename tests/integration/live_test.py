#!/usr/bin/env python3
"""`semap live` against a real `semap serve` on loopback (docs/architecture.md §10).

A synthetic drive is streamed at its own frame rate, as a camera would send it. The
session must finish with every snapshot a file session has, its frames recorded as a video of
all the frames sent, latencies from capture reported by both ends, and a trajectory whose ATE
is within 2x of the same clip mapped from the file (`semap slam`). A client killed
mid-stream must leave a finished session with the map so far; a refused start must say why;
a live session interrupted by a server stop must resume from its recording.

usage: live_test.py SEMAP [--no-accuracy]
  --no-accuracy  (sanitizer builds, several times slower) leaves out what depends on speed: the
                 share of frames tracked and the ATE against the file's
"""
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request

HERE = os.path.dirname(os.path.abspath(__file__))
FRAMES = 150


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    def __init__(self, semap, data):
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.log = open(os.path.join(os.path.dirname(data), f"serve-{self.port}.log"), "w")
        self.process = subprocess.Popen(
            [semap, "serve", "--port", str(self.port), "--data", data, "--no-demo"],
            stdout=self.log, stderr=subprocess.STDOUT)
        for _ in range(100):
            try:
                self.get("/healthz")
                return
            except OSError:
                time.sleep(0.1)
        raise RuntimeError("the server did not start")

    def get(self, path):
        with urllib.request.urlopen(self.url + path, timeout=10) as r:
            return r.read()

    def session(self, id):
        return json.loads(self.get(f"/api/v1/sessions/{id}"))

    def post(self, path):
        request = urllib.request.Request(self.url + path, method="POST", data=b"")
        with urllib.request.urlopen(request, timeout=10) as r:
            return json.loads(r.read())

    def wait(self, id, states=("done", "failed"), timeout=300):
        deadline = time.time() + timeout
        while time.time() < deadline:
            s = self.session(id)
            if s["state"] in states:
                return s
            time.sleep(0.25)
        raise RuntimeError(f"session {id} did not finish: {s}")

    def stop(self):
        self.process.send_signal(signal.SIGTERM)
        self.process.wait(timeout=60)
        self.log.close()


failures = []


def check(condition, what):
    print(("ok   " if condition else "FAIL ") + what, flush=True)
    if not condition:
        failures.append(what)


def ate(semap, session_dir, sequence):
    out = subprocess.run([sys.executable, os.path.join(HERE, "live_trajectory.py"), semap,
                          session_dir, sequence], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def live(semap, server, sequence, *extra):
    return subprocess.run([semap, "live", "--server", server.url, "--camera",
                           os.path.join(sequence, "video.mp4"), "--quiet", *extra],
                          capture_output=True, text=True, timeout=600)


ACCURACY = "--no-accuracy" not in sys.argv[2:]


def main():
    semap = sys.argv[1]
    tmp = tempfile.mkdtemp(prefix="semap-live-")
    try:
        sequence = os.path.join(tmp, "seq")
        # A drive down the synthetic street: at 320x240 the handheld room's ATE swings by 2x
        # from one run to the next with the frames' compression alone, the street's holds.
        subprocess.run([semap, "synth", "--scene", "outdoor", "--trajectory", "driving",
                        "--frames", str(FRAMES), "--width", "320", "--height", "240", "--seed",
                        "1", "-o", sequence], check=True, capture_output=True)
        reference = os.path.join(tmp, "slam")
        subprocess.run([semap, "slam", os.path.join(sequence, "video.mp4"), "-o", reference],
                       check=True, capture_output=True)
        file_ate = json.loads(subprocess.run(
            [semap, "eval", "traj", "--gt", os.path.join(sequence, "groundtruth.txt"), "--est",
             os.path.join(reference, "trajectory.txt"), "--align", "sim3", "--json", "-"],
            check=True, capture_output=True, text=True).stdout)["ate_rmse_m"]

        data = os.path.join(tmp, "data")
        server = Server(semap, data)
        streamed(semap, server, sequence, data, file_ate)
        went_away(semap, server, sequence)
        refused(semap, server, sequence)
        resumed(semap, server, sequence, data)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    if failures:
        print(f"{len(failures)} checks failed")
        sys.exit(1)


def streamed(semap, server, sequence, data, file_ate):
    run = live(semap, server, sequence)
    check(run.returncode == 0, f"semap live exits 0 ({run.stderr.strip()[-300:]})")
    report = json.loads(run.stdout)
    id = report["session"]
    check(report["state"] == "DONE" and report["frames_sent"] == FRAMES,
          f"all {FRAMES} frames sent and the session done: {report['state']}, "
          f"{report['frames_sent']}")
    tracked, dropped = report["frames_tracked"], report["frames_dropped"]
    check(tracked + dropped <= FRAMES and (tracked >= FRAMES * 0.6 or not ACCURACY),
          f"frames tracked {tracked}, dropped {dropped}")
    for stage in ("pose", "keyframe", "fused"):
        here, there = report["latency_ms"][stage], report["server_latency_ms"].get(stage, {})
        check(here["count"] > 0 and there.get("samples", 0) > 0 and here["p50_ms"] > 0,
              f"{stage} latency from capture, client {here['p50_ms']:.0f} ms median, "
              f"server {there.get('median_ms', 0):.0f} ms")
    # The keyframe SLAM refines is in the map before it is final.
    latency = report["latency_ms"]
    check(report["provisional_chunks"] > 0 and
          latency["keyframe"]["p50_ms"] < latency["fused"]["p50_ms"],
          f"{report['provisional_chunks']} provisional chunks; a keyframe first in the map after "
          f"{latency['keyframe']['p50_ms']:.0f} ms, fused after {latency['fused']['p50_ms']:.0f} ms")
    session = server.session(id)
    check(session["state"] == "done" and session["live"], "the REST status: done, live")
    check(session.get("frames_dropped", 0) == dropped, "the status counts the drops")
    for name in ("map.ply", "map.drc", "map.mcap", "trajectory.txt", "keyframes.txt",
                 "report.json", "live.avi"):
        check(name in session["files"], f"{name} in the session's files")
    recording = os.path.join(os.path.dirname(data), "downloaded.avi")
    with open(recording, "wb") as f:
        f.write(server.get(f"/api/v1/sessions/{id}/live.avi"))
    probe = json.loads(subprocess.run([semap, "worker", "--probe", recording], check=True,
                                      capture_output=True, text=True).stdout)
    # Every frame that reached the worker is recorded; the server's own queue to the worker
    # may push some out when the worker is slow (as under a sanitizer), and counts them.
    check(FRAMES - dropped <= probe["frames"] <= FRAMES and
          (probe["width"], probe["height"]) == (320, 240),
          f"the recording holds every frame sent but those dropped: {probe}, {dropped} dropped")
    error = ate(semap, os.path.join(data, "sessions", id), sequence)
    # A map that collapses right after initialisation is thrown away with the poses the client
    # was sent from it; that happens where the tracker sees a fraction of the frames (under a
    # sanitizer), and the session says so.
    warnings = session.get("warnings", [])
    restarted = any("restarted" in w for w in warnings)
    check(error["pairs"] == tracked or
          (not ACCURACY and restarted and 0 < error["pairs"] < tracked),
          f"every tracked frame has a pose ({error['pairs']} of {tracked}; {warnings})")
    # 2x: the frames a live run drops differ from run to run, and so does its ATE. Measured on
    # this clip (2026-12-24, 2 cores): live 2.4-4.1 cm against the file's 2.45 cm over three
    # runs, and 3.0-5.1 cm against 3.80 cm with the tracker stopping at 160 x 120 pixels.
    check(error["ate_rmse_m"] <= 2.0 * file_ate or not ACCURACY,
          f"ATE live {error['ate_rmse_m'] * 100:.2f} cm within 2x of the file's "
          f"{file_ate * 100:.2f} cm")


def streaming_client(semap, server, sequence):
    """`semap live` in the background, 3 s into its stream."""
    client = subprocess.Popen([semap, "live", "--server", server.url, "--camera",
                               os.path.join(sequence, "video.mp4"), "--quiet"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(3)
    return client


def went_away(semap, server, sequence):
    """A client killed mid-stream: the session maps what it got and finishes."""
    before = {s["id"] for s in json.loads(server.get("/api/v1/sessions"))["sessions"]}
    client = streaming_client(semap, server, sequence)
    client.kill()
    client.wait()
    ids = [s["id"] for s in json.loads(server.get("/api/v1/sessions"))["sessions"]
           if s["id"] not in before]
    check(len(ids) == 1, "the killed client's session is listed")
    session = server.wait(ids[0])
    check(session["state"] == "done" and "map.ply" in session["files"],
          f"its session is done with a map: {session['state']}")
    check(0 < session["frames_read"] < FRAMES, f"of the frames it got: {session['frames_read']}")
    check(any("went away" in w for w in session["warnings"]),
          f"a warning says the client went away: {session['warnings']}")


def refused(semap, server, sequence):
    run = live(semap, server, sequence, "--calib", "no-such-preset")
    check(run.returncode != 0 and "bad_calibration" in run.stderr + run.stdout,
          f"an unknown calibration is refused with its reason ({run.stderr.strip()[-200:]})")
    run = live(semap, server, sequence, "--model", "no-such-model")
    check(run.returncode != 0 and "unknown_model" in run.stderr + run.stdout,
          "an unknown model is refused with its reason")


def resumed(semap, server, sequence, data):
    """A server stop interrupts a live session; it resumes from its recording."""
    before = {s["id"] for s in json.loads(server.get("/api/v1/sessions"))["sessions"]}
    client = streaming_client(semap, server, sequence)
    server.stop()
    client.wait(timeout=60)
    restarted = Server(semap, data)
    ids = [s["id"] for s in json.loads(restarted.get("/api/v1/sessions"))["sessions"]
           if s["id"] not in before]
    session = restarted.session(ids[0])
    check(session["state"] == "interrupted", f"a server stop interrupts it: {session['state']}")
    with open(os.path.join(data, "sessions", ids[0], "live.avi.txt")) as f:
        recorded = sum(1 for line in f if not line.startswith("#"))
    restarted.post(f"/api/v1/sessions/{ids[0]}/resume")
    session = restarted.wait(ids[0])
    check(session["state"] == "done" and session["frames_read"] == recorded,
          f"resumed, it maps its {recorded} recorded frames: {session['state']}, "
          f"{session['frames_read']}")
    restarted.stop()


if __name__ == "__main__":
    main()
