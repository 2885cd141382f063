"""The VLM labeler against a fake chat-completions server on 127.0.0.1 (never the internet)."""

from __future__ import annotations

import base64
import io
import socket

import numpy as np
import pytest
from PIL import Image

from switchvla.data.synthetic import synthetic_episode
from switchvla.errors import ConfigError
from switchvla.labeling.base import LabelingError
from switchvla.labeling.png import encode_png
from switchvla.labeling.vlm import SYSTEM_PROMPT, VLMConfig, VLMLabeler
from switchvla.labeling.vlm_client import ChatClient, VLMError, parse_binary_answer

from .fake_vlm import serve_fake_vlm, serve_redirect

LENGTH, SEGMENT = 150, (40, 100)  # samples at frames 0, 45, 90, 135: two in contact


def config(url: str, **overrides) -> VLMConfig:
    values = {"endpoint": url, "api_key_env": "FAKE_VLM_KEY", "retry_backoff_s": 0.01, "window": 1}
    values["allow_insecure_http"] = True  # the fake servers speak plain http on 127.0.0.1
    values.update(overrides)
    return VLMConfig(**values)


@pytest.fixture(autouse=True)
def api_key(monkeypatch):
    monkeypatch.setenv("FAKE_VLM_KEY", "sk-test")


def test_png_encoder_is_read_back_by_pillow():
    image = np.random.default_rng(0).integers(0, 256, (5, 7, 3), dtype=np.uint8)
    np.testing.assert_array_equal(np.asarray(Image.open(io.BytesIO(encode_png(image)))), image)


def test_answers_are_parsed_strictly():
    assert parse_binary_answer(" 1\n") == 1 and parse_binary_answer("0") == 0
    for text in ("Yes", "1.", "'1'", "10", "", "1 0"):
        assert parse_binary_answer(text) is None


def test_vlm_labels_the_acting_wrist_camera_with_the_paper_prompt():
    episode = synthetic_episode(length=LENGTH, segment=SEGMENT, arm="left", target="coke_bottle")
    with serve_fake_vlm() as fake:
        labeler = VLMLabeler(config(fake.url))
        labels = labeler.label(episode)
    assert len(fake.requests) == 4  # 1/3 Hz at 15 fps: frames 0, 45, 90, 135
    body = fake.requests[0]
    assert body["model"] == "gpt-4o" and body["temperature"] == 0.0 and body["max_tokens"] == 1
    assert body["messages"][0] == {"role": "system", "content": SYSTEM_PROMPT}
    user = body["messages"][1]["content"][0]["text"]
    assert "grasped/touched coke bottle or its edge" in user
    assert fake.headers[0]["Authorization"] == "Bearer sk-test"
    # Image of frame 45 (in contact) is the left wrist camera's, sent losslessly as PNG.
    urls = [r["messages"][1]["content"][1]["image_url"]["url"] for r in fake.requests]
    sent = [np.asarray(Image.open(io.BytesIO(base64.b64decode(u.split(",")[1])))) for u in urls]
    assert any(np.array_equal(s, episode.images["left_wrist"][45]) for s in sent)
    # Answers 0,1,1,0 imputed (frames 23..112), then cut to where the gripper can hold
    # something (closing from frame 37, open again at 102).
    expected = np.zeros(LENGTH, np.int8)
    expected[37:102] = 1
    np.testing.assert_array_equal(labels, expected)
    assert (labels == episode.contact_state).mean() > 0.95
    assert labeler.last_counts == {"asked": 4, "invalid": 0, "eliminated": 0}


def test_gripper_eliminates_false_positives():
    episode = synthetic_episode(length=LENGTH, segment=SEGMENT)
    with serve_fake_vlm("always_one") as fake:
        labeler = VLMLabeler(config(fake.url, refine_with_gripper=False))
        labels = labeler.label(episode)
    assert labeler.last_counts["eliminated"] == 2  # frames 0 and 135: the gripper is open
    assert labels[:23].sum() == 0 and labels[23:113].all() and labels[113:].sum() == 0


def test_answers_other_than_0_or_1_are_refused():
    episode = synthetic_episode(length=LENGTH, segment=SEGMENT)
    with serve_fake_vlm("chatty") as fake, pytest.raises(VLMError, match="none of 4 answers"):
        VLMLabeler(config(fake.url)).label(episode)


def test_transient_errors_are_retried():
    episode = synthetic_episode(length=LENGTH, segment=SEGMENT)
    with serve_fake_vlm("flaky") as fake:
        fake.failures_left = 2
        labels = VLMLabeler(config(fake.url, concurrency=1)).label(episode)
    assert len(fake.requests) == 6 and labels.sum() > 0


def test_http_errors_name_the_endpoint():
    with serve_fake_vlm("status_400") as fake:
        client = ChatClient(
            fake.url, "gpt-4o", max_retries=3, retry_backoff_s=0.01, allow_insecure_http=True
        )
        with pytest.raises(VLMError, match=rf"VLM endpoint {fake.url} answered HTTP 400"):
            client.complete("s", "u", "data:image/png;base64,")
        assert len(fake.requests) == 1  # a client error is not retried


def test_unreachable_endpoint_names_it():
    with socket.socket() as probe:  # a port on 127.0.0.1 that nothing listens on
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    url = f"http://127.0.0.1:{port}/v1/chat/completions"
    client = ChatClient(
        url, "m", timeout_s=2, max_retries=1, retry_backoff_s=0.01, allow_insecure_http=True
    )
    with pytest.raises(VLMError, match=rf"VLM endpoint {url} unreachable .*after 2 attempts"):
        client.complete("s", "u", "data:image/png;base64,")


def test_missing_api_key_or_target_is_a_clear_error(monkeypatch):
    monkeypatch.delenv("FAKE_VLM_KEY")
    with pytest.raises(LabelingError, match="set the environment variable FAKE_VLM_KEY"):
        VLMLabeler(config("http://127.0.0.1:9/"))
    monkeypatch.setenv("FAKE_VLM_KEY", "x")
    episode = synthetic_episode(length=30)
    episode.extras.pop("target")
    with pytest.raises(LabelingError, match=r"extras\['target'\] missing"):
        VLMLabeler(config("http://127.0.0.1:9/")).label(episode)


def test_a_plain_http_endpoint_is_refused_unless_the_config_allows_it():
    url = "http://127.0.0.1:9/v1/chat/completions"
    with pytest.raises(ConfigError, match=rf"VLM endpoint {url} is plain http.*allow_insecure"):
        VLMConfig(endpoint=url)
    with pytest.raises(ConfigError, match="plain http"):
        ChatClient(url, "m")  # the client alone refuses it too
    with pytest.raises(ConfigError, match="must be an https:// URL"):
        VLMConfig(endpoint="ftp://example.org/v1")
    with pytest.raises(ConfigError, match="allow_insecure_http must be true or false, got 'yes'"):
        VLMConfig(endpoint=url, allow_insecure_http="yes")
    allowed = VLMConfig(endpoint=url, api_key_env=None, allow_insecure_http=True)
    assert allowed.client().allow_insecure_http
    assert not VLMConfig().allow_insecure_http  # the shipped default: https only
    assert "allow_insecure_http" not in VLMLabeler(config(url)).fingerprint()


@pytest.mark.parametrize("status", [302, 307])
def test_a_redirect_is_refused_and_the_key_never_reaches_the_other_server(status):
    """urllib would resend the Bearer key to the redirect's target (as a GET for 302) and take
    its answer as a label; refused, naming the target, before anything reaches it."""
    with serve_fake_vlm("always_one") as other:
        with serve_redirect(other.url, status) as url:
            client = ChatClient(url, "m", api_key="sk-secret", allow_insecure_http=True)
            with pytest.raises(VLMError, match=rf"redirected \(HTTP {status}\) to '{other.url}'"):
                client.complete("s", "u", "data:image/png;base64,")
        assert other.methods == []
        assert not any("Authorization" in headers for headers in other.headers)


@pytest.mark.parametrize(
    ("body", "named"),
    [
        ("<html>busy</html>", "an answer that is not JSON"),
        ('["1"]', r"no chat completion \(no 'choices' list\)"),
        ('{"choices": []}', "0 choices where one was asked for"),
        ('{"choices": [{"message": {"content": "1"}}, {"message": {"content": "0"}}]}',
         "2 choices where one was asked for"),
        ('{"choices": [{"message": {"content": 1}}]}', "a message content of type int, not text"),
        ('{"choices": [{"message": {"content": null}}]}', "a message content of type NoneType"),
        ('{"choices": [{"message": {"content": [{"type": "image"}]}}]}',
         "message content parts that are not all text"),
    ],
    ids=["not-json", "no-choices", "no-choice", "two-choices", "number", "null", "no-text-part"],
)  # fmt: skip
def test_a_malformed_answer_is_refused_naming_what_is_wrong(body, named):
    with serve_fake_vlm() as fake:
        fake.body = body
        client = ChatClient(fake.url, "m", allow_insecure_http=True)
        with pytest.raises(VLMError, match=rf"VLM endpoint {fake.url} sent {named}"):
            client.complete("s", "u", "data:image/png;base64,")


def test_a_well_formed_answer_in_text_parts_is_joined():
    with serve_fake_vlm() as fake:
        fake.body = '{"choices": [{"message": {"content": [{"type": "text", "text": "1"}]}}]}'
        client = ChatClient(fake.url, "m", allow_insecure_http=True)
        assert client.complete("s", "u", "data:image/png;base64,") == "1"
