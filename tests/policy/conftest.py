"""Fixtures of the policy tests: a tiny synthetic dataset and one instruction encoder."""

from __future__ import annotations

import pytest
import torch

from switchvla.policies.common.language import InstructionEncoder
from switchvla.policies.switchvla.configuration_switchvla import make_config
from tests.policy.helpers import make_dataset


@pytest.fixture(autouse=True)
def _one_thread():
    """Small tensors on a shared 2-core machine: one thread avoids OpenMP contention."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture(scope="session")
def dataset_dir(tmp_path_factory):
    return make_dataset(tmp_path_factory.mktemp("policy") / "dataset")


@pytest.fixture(scope="session")
def tiny_config():
    return make_config("tiny")


@pytest.fixture(scope="session")
def encoder(tiny_config):
    return InstructionEncoder(tiny_config)
