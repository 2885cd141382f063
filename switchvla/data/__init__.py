"""Demonstration datasets: the episode record, the LeRobot v3 writer/reader, importers."""
