"""Every command of pegg, one module each: it parses the command line, calls the library and
reports. The ``python -m`` forms outside this package are two-line shims calling its ``main``.

- ``pegg-train``, ``python train.py``: :mod:`pegg.cli.train` (runs :mod:`pegg.training.run`);
- ``pegg-eval``, ``python eval.py``: :mod:`pegg.cli.eval` (:mod:`pegg.evaluation`);
- ``pegg-prepare``, ``python -m pegg.cli.prepare``: :mod:`pegg.cli.prepare`
  (:mod:`pegg.data.prepared`);
- ``pegg-import``: :mod:`pegg.cli.import_weights` (:mod:`pegg.training.import_weights`);
- ``pegg-export``: :mod:`pegg.cli.export` (:mod:`pegg.inference.export.writer`);
- ``pegg-predict``: :mod:`pegg.cli.predict` (:mod:`pegg.inference.files.predictions`);
- ``pegg-calibrate``: :mod:`pegg.cli.calibrate` (:mod:`pegg.handeye`);
- ``pegg-synth``, ``python -m pegg.data.synthetic``: :mod:`pegg.cli.synth`
  (:mod:`pegg.data.synthetic`);
- ``python -m pegg.sim``: :mod:`pegg.cli.sim` (:mod:`pegg.sim.trials`);
- ``python -m pegg.sim.table``: :mod:`pegg.cli.sim_table` (:mod:`pegg.sim.table`);
- ``python -m pegg.sweeps``: :mod:`pegg.cli.sweeps` (:mod:`pegg.sweeps.rebuild`).

:mod:`pegg.cli.common` holds what the Hydra commands share (the config folder, the error report,
the run-folder guard).
"""
