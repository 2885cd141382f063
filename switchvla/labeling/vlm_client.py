"""A minimal client for OpenAI-compatible chat-completions endpoints (urllib only).

One request per image: system prompt, user text and the image as a base64 PNG data URL.
Transient failures (connection errors, timeouts, HTTP 429 and 5xx) are retried with backoff;
every failure that remains is a `VLMError` naming the endpoint.
"""

from __future__ import annotations

import http.client
import json
import time
import urllib.error
import urllib.request
from dataclasses import dataclass
from typing import Any

from switchvla.labeling.base import LabelingError

RETRY_STATUS = frozenset({408, 409, 429, 500, 502, 503, 504})


class VLMError(LabelingError):
    """The endpoint could not be reached or gave no usable answer."""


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
                with urllib.request.urlopen(request, timeout=self.timeout_s) as response:
                    payload = response.read()
                break
            except urllib.error.HTTPError as error:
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
        try:
            content = json.loads(payload)["choices"][0]["message"]["content"]
        except (ValueError, KeyError, IndexError, TypeError):
            snippet = payload[:200].decode("utf-8", "replace")
            raise VLMError(
                f"VLM endpoint {self.endpoint} sent no chat completion: {snippet!r}"
            ) from None
        if isinstance(content, list):  # some servers return content parts
            content = "".join(part.get("text", "") for part in content if isinstance(part, dict))
        return str(content)


def parse_binary_answer(text: str) -> int | None:
    """1 or 0 if the answer is exactly that digit (surrounding whitespace aside), else None."""
    answer = text.strip()
    return int(answer) if answer in ("0", "1") else None
