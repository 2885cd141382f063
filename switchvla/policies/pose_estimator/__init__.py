"""The pose estimator: camera images and joints -> every object's pose."""
