"""Scene + poses -> images and per-pixel ground truth, written as a sequence directory."""
