"""The experiments' tests use the policy tests' fixtures (tiny datasets, configs)."""

from tests.policy.conftest import *  # noqa: F403
