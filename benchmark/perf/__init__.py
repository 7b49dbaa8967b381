"""The performance benchmarks behind ``horizon-bench bench``: each measures on this machine and
returns one JSON-ready dict, named with the machine (``benchmark.machine``); the command line
only parses and prints.

- ``common``: the median timer, the paper's eight analytic frames, a spec's first camera alone,
  Mitsuba's timed sky bake.
- ``detect``: gradient sampling with and without native distortion, beside a full-frame remap, and
  ``robust`` at its defaults, with both datapaths' operation counts (``detector.op_counts``).
- ``render``: seconds per rendered image for each preset and renderer.
- ``quality``: what the sample count costs: noise against a reference count, and a figure.
- ``score``: scoring the paper's 7,300 frame-camera pairs.
- ``fxp``: the fixed-point detector's speed and its agreement with the float detector.
- ``fpga``: the search core in RTL beside the paper's Table 1.
"""
