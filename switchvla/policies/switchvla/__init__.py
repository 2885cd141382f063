"""The SwitchVLA policy: configuration, modeling, processor, sampler and the run-time policy."""
