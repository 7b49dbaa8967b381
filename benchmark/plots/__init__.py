"""Figures: matplotlib on the Agg backend, written as PNG files."""

import matplotlib

matplotlib.use("Agg")
