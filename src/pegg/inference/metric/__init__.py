"""The metric-scale search: a frame with its camera becomes grasps in metres.

- :mod:`~pegg.inference.metric.plane`: the table plane, fitted or known;
- :mod:`~pegg.inference.metric.tiling`: the frame resampled to the network's metres per pixel,
  in one pass or in tiles;
- :mod:`~pegg.inference.metric.jaws`: the jaw clearance check;
- :mod:`~pegg.inference.metric.grasps`: the search itself and its result;
- :mod:`~pegg.inference.metric.shortfall`: why a frame gave fewer grasps than asked.
"""
