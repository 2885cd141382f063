"""MT-ACT: ACT with language conditioning (RoboAgent), a baseline of the paper."""
