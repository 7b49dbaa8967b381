"""Sequences x detectors -> detections -> scores -> sweeps -> leaderboards; also the command line."""
