"""Screenshot of Rerun's web viewer showing an ``.rrd`` file, headless (how docs/img/review.png was made).

Serves the web viewer with the wheel's ``rerun --serve-web``, the ``.rrd`` over HTTP (so the viewer
loads it as a file, blueprint first, not as a live stream), opens it in headless Chromium rendering
WebGL with SwiftShader, waits in real time for the viewer to load, and takes the screenshot through the
DevTools protocol (Chromium's own ``--screenshot`` fires before the viewer's WebAssembly has started).
Standard library only; needs ``chromium`` on the PATH (Debian: ``apt-get install -y chromium``).

Run: ``.venv/bin/python docs/img/capture_review.py review.rrd docs/img/review.png [--wait 90]``
"""

from __future__ import annotations

import argparse
import base64
import functools
import http.server
import json
import os
import shutil
import socket
import struct
import subprocess
import tempfile
import threading
import time
import urllib.parse
import urllib.request
from pathlib import Path

from durumi_fdi.review.session import rerun_executable


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class _CorsHandler(http.server.SimpleHTTPRequestHandler):
    def end_headers(self) -> None:
        self.send_header("Access-Control-Allow-Origin", "*")
        super().end_headers()

    def log_message(self, *args: object) -> None:
        pass


# -- a minimal WebSocket client for the DevTools protocol --------------------------------------------------

def _ws_connect(url: str) -> socket.socket:
    hostport, path = url.removeprefix("ws://").split("/", 1)
    host, port = hostport.split(":")
    s = socket.create_connection((host, int(port)), timeout=120)
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall((f"GET /{path} HTTP/1.1\r\nHost: {hostport}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
               f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n").encode())
    head = b""
    while b"\r\n\r\n" not in head:
        head += s.recv(4096)
    if b" 101 " not in head.split(b"\r\n")[0]:
        raise RuntimeError(f"DevTools refused the WebSocket: {head[:200]!r}")
    return s


def _ws_send(s: socket.socket, text: str) -> None:
    data = text.encode()
    n = len(data)
    head = bytearray([0x81])
    head += bytes([0x80 | n]) if n < 126 else bytes([0x80 | 126]) + struct.pack(">H", n) if n < 65536 else (
        bytes([0x80 | 127]) + struct.pack(">Q", n))
    mask = os.urandom(4)
    s.sendall(bytes(head) + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(data)))


def _recv(s: socket.socket, n: int) -> bytes:
    out = bytearray()
    while len(out) < n:
        chunk = s.recv(n - len(out))
        if not chunk:
            raise EOFError("DevTools closed the connection")
        out += chunk
    return bytes(out)


def _ws_recv(s: socket.socket) -> str:
    parts = []
    while True:
        b0, b1 = _recv(s, 2)
        n = b1 & 0x7F
        if n == 126:
            n = struct.unpack(">H", _recv(s, 2))[0]
        elif n == 127:
            n = struct.unpack(">Q", _recv(s, 8))[0]
        parts.append(_recv(s, n))
        if b0 & 0x80:
            return b"".join(parts).decode()


def _call(s: socket.socket, msg_id: int, method: str, params: dict | None = None) -> dict:
    _ws_send(s, json.dumps({"id": msg_id, "method": method, "params": params or {}}))
    while True:
        msg = json.loads(_ws_recv(s))
        if msg.get("id") == msg_id:
            return msg


def capture(rrd: Path, out: Path, wait_s: float = 90.0, width: int = 1600, height: int = 1000) -> Path:
    """Write a PNG of the web viewer showing ``rrd`` after ``wait_s`` seconds."""
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        raise SystemExit("chromium not found (Debian: apt-get install -y chromium)")
    web, grpc, files, devtools = free_port(), free_port(), free_port(), free_port()
    viewer = subprocess.Popen([str(rerun_executable()), "--serve-web", "--web-viewer-port", str(web),
                               "--port", str(grpc)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    httpd = http.server.ThreadingHTTPServer(
        ("127.0.0.1", files), functools.partial(_CorsHandler, directory=str(rrd.resolve().parent)))
    threading.Thread(target=httpd.serve_forever, daemon=True).start()
    profile = tempfile.mkdtemp(prefix="chromium-")
    file_url = urllib.parse.quote(f"http://127.0.0.1:{files}/{rrd.name}", safe="")
    page_url = f"http://127.0.0.1:{web}/?url={file_url}&renderer=webgl"
    browser = None
    try:
        for _ in range(100):
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", web)) == 0:
                    break
            time.sleep(0.1)
        browser = subprocess.Popen([
            chromium, "--headless", "--no-sandbox", "--use-gl=angle", "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader", "--disable-background-networking", "--disable-component-update",
            "--disable-sync", "--no-first-run", f"--user-data-dir={profile}", f"--window-size={width},{height}",
            f"--remote-debugging-port={devtools}", "--remote-allow-origins=*", page_url],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        page = None
        for _ in range(200):
            try:
                pages = json.load(urllib.request.urlopen(f"http://127.0.0.1:{devtools}/json/list", timeout=2))
                page = next(p for p in pages if p.get("type") == "page")
                break
            except (OSError, StopIteration, ValueError):
                time.sleep(0.1)
        if page is None:
            raise SystemExit("chromium's DevTools did not come up")
        ws = _ws_connect(page["webSocketDebuggerUrl"])
        _call(ws, 1, "Emulation.setDeviceMetricsOverride",
              {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": False})
        time.sleep(wait_s)
        shot = _call(ws, 2, "Page.captureScreenshot", {"format": "png"})
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_bytes(base64.b64decode(shot["result"]["data"]))
        return out
    finally:
        if browser is not None:
            browser.terminate()
            browser.wait(timeout=30)
        httpd.shutdown()
        viewer.terminate()
        viewer.wait(timeout=30)
        shutil.rmtree(profile, ignore_errors=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rrd", type=Path)
    ap.add_argument("png", type=Path)
    ap.add_argument("--wait", type=float, default=90.0, help="seconds to let the viewer load (SwiftShader is slow)")
    ap.add_argument("--size", default="1600x1000")
    a = ap.parse_args()
    w, h = (int(x) for x in a.size.split("x"))
    print(capture(a.rrd, a.png, a.wait, w, h))


if __name__ == "__main__":
    main()
