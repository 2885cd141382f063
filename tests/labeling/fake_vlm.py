"""A tiny OpenAI-compatible chat-completions server on 127.0.0.1 for the VLM tests.

It answers from the image itself: the synthetic wrist camera is red while in contact, so
'1' when red dominates the picture, '0' otherwise (the ground truth, seen by a perfect VLM).
"""

from __future__ import annotations

import base64
import io
import json
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import numpy as np
from PIL import Image


@dataclass
class FakeVLM:
    url: str = ""
    mode: str = "truth"  # truth | always_one | chatty | status_400 | flaky
    requests: list[dict] = field(default_factory=list)
    headers: list[dict] = field(default_factory=list)
    failures_left: int = 0
    lock: threading.Lock = field(default_factory=threading.Lock)

    def answer(self, body: dict) -> tuple[int, str]:
        if self.mode == "status_400":
            return 400, '{"error": {"message": "bad model"}}'
        url = body["messages"][1]["content"][1]["image_url"]["url"]
        if not url.startswith("data:image/png;base64,"):
            return 400, '{"error": {"message": "expected a PNG data URL"}}'
        image = np.asarray(Image.open(io.BytesIO(base64.b64decode(url.split(",", 1)[1]))))
        red = image[..., 0].mean() > image[..., 2].mean() + 50
        with self.lock:
            if self.mode == "flaky" and self.failures_left > 0:
                self.failures_left -= 1
                return 503, "busy"
        text = {"always_one": "1", "chatty": "Yes, 1."}.get(self.mode, "1" if red else "0")
        return 200, json.dumps({"choices": [{"message": {"role": "assistant", "content": text}}]})


@contextmanager
def serve_fake_vlm(mode: str = "truth") -> Iterator[FakeVLM]:
    fake = FakeVLM(mode=mode)

    class Handler(BaseHTTPRequestHandler):
        def do_POST(self) -> None:
            body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
            with fake.lock:
                fake.requests.append(body)
                fake.headers.append(dict(self.headers))
            status, text = fake.answer(body)
            payload = text.encode()
            self.send_response(status)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(payload)))
            self.end_headers()
            self.wfile.write(payload)

        def log_message(self, *args: object) -> None:
            pass

    server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    fake.url = f"http://127.0.0.1:{server.server_address[1]}/v1/chat/completions"
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield fake
    finally:
        server.shutdown()
        server.server_close()
        thread.join(timeout=5)
