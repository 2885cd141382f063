"""A tiny OpenAI-compatible chat-completions server on 127.0.0.1 for the VLM tests.

It answers from the image itself: the synthetic wrist camera is red while in contact, so
'1' when red dominates the picture, '0' otherwise (the ground truth, seen by a perfect VLM).
`serve_redirect` is an endpoint that only redirects, to test where the API key may go.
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
    body: str | None = None  # when set, every POST is answered 200 with exactly this
    methods: list[str] = field(default_factory=list)  # of every request, GET ones included
    lock: threading.Lock = field(default_factory=threading.Lock)

    def answer(self, body: dict) -> tuple[int, str]:
        if self.body is not None:
            return 200, self.body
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
                fake.methods.append("POST")
                fake.requests.append(body)
                fake.headers.append(dict(self.headers))
            self.reply(*fake.answer(body))

        def do_GET(self) -> None:  # what urllib turns a POST into on a 301/302/303 redirect
            with fake.lock:
                fake.methods.append("GET")
                fake.headers.append(dict(self.headers))
            self.reply(200, json.dumps({"choices": [{"message": {"content": "1"}}]}))

        def reply(self, status: int, text: str) -> None:
            payload = text.encode()
            self.send_response(status)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(payload)))
            self.end_headers()
            self.wfile.write(payload)

        def log_message(self, *args: object) -> None:
            pass

    with _serving(Handler) as base:
        fake.url = f"{base}/v1/chat/completions"
        yield fake


@contextmanager
def serve_redirect(location: str, status: int = 307) -> Iterator[str]:
    """An endpoint that answers every request with a redirect to `location`; yields its URL."""

    class Handler(BaseHTTPRequestHandler):
        def do_POST(self) -> None:
            self.rfile.read(int(self.headers.get("Content-Length", 0)))
            self.send_response(status)
            self.send_header("Location", location)
            self.send_header("Content-Length", "0")
            self.end_headers()

        def log_message(self, *args: object) -> None:
            pass

    with _serving(Handler) as base:
        yield f"{base}/v1/chat/completions"


@contextmanager
def _serving(handler: type[BaseHTTPRequestHandler]) -> Iterator[str]:
    """`handler` served on a free port of 127.0.0.1 in a thread; yields http://127.0.0.1:PORT."""
    server = ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}"
    finally:
        server.shutdown()
        server.server_close()
        thread.join(timeout=5)
