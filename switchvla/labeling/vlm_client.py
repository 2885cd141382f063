"""A minimal client for OpenAI-compatible chat-completions endpoints (urllib only).

One request per image: system prompt, user text and the image as a base64 PNG data URL.
Transient failures (connection errors, timeouts, HTTP 429 and 5xx) are retried with backoff;
every failure that remains is a `VLMError` naming the endpoint.

The request carries the API key, so where it may go is narrow:

- the endpoint must be `https://`; plain `http://` (the key and the images in clear text) only
  with `allow_insecure_http`, meant for a server on the local machine or network;
- redirects are never followed, not even to the same host: a chat-completions endpoint has no
  reason to redirect, urllib would resend the `Authorization` header to whatever address the
  answer names (as a GET for 301/302/303), and the answer from there would be taken as labels.
  A redirect is a `VLMError` naming its target, to be written into the config if trusted;
- the answer must be one chat completion: a JSON object whose `choices` holds exactly one
  choice whose `message.content` is text (or a list of text parts); anything else is a
  `VLMError` saying what was wrong. Whether the text is a label is the caller's business
  (`parse_binary_answer`).
"""

from __future__ import annotations

import http.client
import json
import time
import urllib.error
import urllib.parse
import urllib.request
from dataclasses import dataclass
from typing import Any

from switchvla.errors import ConfigError
from switchvla.labeling.base import LabelingError

RETRY_STATUS = frozenset({408, 409, 429, 500, 502, 503, 504})


class VLMError(LabelingError):
    """The endpoint could not be reached or gave no usable answer."""


def check_endpoint(endpoint: str, allow_insecure_http: bool) -> None:
    """Refuse an endpoint the key must not be sent to: not http(s), or http when not allowed."""
    if not isinstance(allow_insecure_http, bool):
        raise ConfigError(
            f"VLM allow_insecure_http must be true or false, got {allow_insecure_http!r}"
        )
    scheme = urllib.parse.urlsplit(str(endpoint)).scheme.lower()
    if scheme == "https" or (scheme == "http" and allow_insecure_http):
        return
    if scheme == "http":
        raise ConfigError(
            f"VLM endpoint {endpoint} is plain http: the API key and the images would travel "
            "unencrypted; use https, or set allow_insecure_http: true (configs/labeling/vlm.yaml) "
            "for a server on a trusted network"
        )
    raise ConfigError(f"VLM endpoint {endpoint!r} must be an https:// URL")


class _RefuseRedirects(urllib.request.HTTPRedirectHandler):
    """Turns every redirect into the `HTTPError` it came as: the key stays where it was sent."""

    def redirect_request(
        self, req: urllib.request.Request, fp: Any, code: int, msg: str, headers: Any, newurl: str
    ) -> None:
        return None


_OPENER = urllib.request.build_opener(_RefuseRedirects())


@dataclass(frozen=True)
class ChatClient:
    endpoint: str
    model: str
    api_key: str | None = None
    timeout_s: float = 30.0
    max_retries: int = 3
    retry_backoff_s: float = 2.0
    temperature: float = 0.0
    max_tokens: int | None = 1
    allow_insecure_http: bool = False  # plain http:// accepted (a local server)

    def __post_init__(self) -> None:
        check_endpoint(self.endpoint, self.allow_insecure_http)

    def request_body(self, system: str, user: str, image_url: str) -> dict[str, Any]:
        body: dict[str, Any] = {
            "model": self.model,
            "temperature": self.temperature,
            "messages": [
                {"role": "system", "content": system},
                {
                    "role": "user",
                    "content": [
                        {"type": "text", "text": user},
                        {"type": "image_url", "image_url": {"url": image_url}},
                    ],
                },
            ],
        }
        if self.max_tokens is not None:
            body["max_tokens"] = self.max_tokens
        return body

    def complete(self, system: str, user: str, image_url: str) -> str:
        """The text of the first choice's message."""
        data = json.dumps(self.request_body(system, user, image_url)).encode()
        headers = {"Content-Type": "application/json"}
        if self.api_key:
            headers["Authorization"] = f"Bearer {self.api_key}"
        for attempt in range(self.max_retries + 1):
            request = urllib.request.Request(
                self.endpoint, data=data, headers=headers, method="POST"
            )
            try:
                with _OPENER.open(request, timeout=self.timeout_s) as response:
                    payload = response.read()
                break
            except urllib.error.HTTPError as error:
                if 300 <= error.code < 400:
                    target = error.headers.get("Location") if error.headers else None
                    raise VLMError(
                        f"VLM endpoint {self.endpoint} redirected (HTTP {error.code}) to "
                        f"{target!r}; redirects are not followed so that the API key is sent "
                        "nowhere else: set endpoint to that address if you trust it"
                    ) from None
                detail = error.read()[:300].decode("utf-8", "replace")
                problem = f"answered HTTP {error.code}: {detail}"
                if error.code not in RETRY_STATUS:
                    raise VLMError(f"VLM endpoint {self.endpoint} {problem}") from None
            except (urllib.error.URLError, http.client.HTTPException, OSError) as error:
                reason = getattr(error, "reason", error)
                problem = f"unreachable ({reason})"
            if attempt == self.max_retries:
                raise VLMError(
                    f"VLM endpoint {self.endpoint} {problem} (after {attempt + 1} attempts)"
                )
            time.sleep(self.retry_backoff_s * 2**attempt)
        return self._content(payload)

    def _content(self, payload: bytes) -> str:
        """The one choice's text; a `VLMError` naming what is wrong with any other answer."""
        snippet = payload[:200].decode("utf-8", "replace")

        def malformed(problem: str) -> VLMError:
            return VLMError(f"VLM endpoint {self.endpoint} sent {problem}: {snippet!r}")

        try:
            answer = json.loads(payload)
        except ValueError:
            raise malformed("an answer that is not JSON") from None
        choices = answer.get("choices") if isinstance(answer, dict) else None
        if not isinstance(choices, list):
            raise malformed("no chat completion (no 'choices' list)")
        if len(choices) != 1:
            raise malformed(f"{len(choices)} choices where one was asked for")
        message = choices[0].get("message") if isinstance(choices[0], dict) else None
        content = message.get("content") if isinstance(message, dict) else None
        if isinstance(content, list):  # some servers return content parts
            texts = [p.get("text") for p in content if isinstance(p, dict)]
            if len(texts) != len(content) or not all(isinstance(t, str) for t in texts):
                raise malformed("message content parts that are not all text")
            content = "".join(texts)
        if not isinstance(content, str):
            raise malformed(f"a message content of type {type(content).__name__}, not text")
        return content


def parse_binary_answer(text: str) -> int | None:
    """1 or 0 if the answer is exactly that digit (surrounding whitespace aside), else None."""
    answer = text.strip()
    return int(answer) if answer in ("0", "1") else None
