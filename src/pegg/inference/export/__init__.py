"""Export of a network to ONNX / OpenVINO files.

- :mod:`~pegg.inference.export.writer`: the files and their metadata (the network card);
- :mod:`~pegg.inference.export.folding`: BatchNorm folded into the convolutions;
- :mod:`~pegg.inference.export.quantise`: INT8 post-training quantisation with NNCF.
"""
