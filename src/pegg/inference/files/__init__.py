"""pegg-predict's files: a user's frames in, grasp files out.

- :mod:`~pegg.inference.files.images`, :mod:`~pegg.inference.files.frames`: colour and depth
  files, their pairing and units, a frame with its camera;
- :mod:`~pegg.inference.files.intrinsics`: intrinsics in every format read;
- :mod:`~pegg.inference.files.limits`: bounds checked from the files' headers;
- :mod:`~pegg.inference.files.records`: grasps as records (JSON, CSV);
- :mod:`~pegg.inference.files.pictures`: the picture of a frame's grasps;
- :mod:`~pegg.inference.files.staging`: output folders that appear whole;
- :mod:`~pegg.inference.files.predictions`: the run over a user's files.
"""
