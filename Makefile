# pegg: set-up, demo, tests and benchmarks. `make demo` and `make test` install what they need.
PYTHON ?= python3
VENV ?= .venv
# torch first, from this spec: a plain `torch` requirement would pull a multi-GB CUDA build.
TORCH_SPEC ?= torch==2.13.0
PY := $(VENV)/bin/python
STAMP := $(VENV)/.pegg-installed
DATA_DIR ?= data
DEMO_DIR ?= logs/demo
DEMO_SCENES ?= 300

export WANDB_MODE ?= offline
export WANDB_SILENT ?= true

.PHONY: install data data-sim data-real demo test test-all lint bench bench-gpu clean

install: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q "$(TORCH_SPEC)"
	$(PY) -m pip install -q -e ".[dev,deploy]"
	touch $(STAMP)

# The embedded default dataset: complex synthetic scenes in Jacquard's layout (about 1 min on 2
# cores; the files do not depend on --workers). In the data targets camera.json marks a finished
# set; a set an interrupted run left unfinished is generated again (--overwrite deletes only
# pegg-synth's own files; a folder holding anything else is still refused).
data: install
	test -f $(DATA_DIR)/synthetic_jacquard_480/camera.json || $(VENV)/bin/pegg-synth --format jacquard --out $(DATA_DIR)/synthetic_jacquard_480 \
		--scenes $(DEMO_SCENES) --size 480 --seed 0 --background cluttered --objects 1-4 --workers 2 --overwrite

# The simulator's training set (data=synthetic_sim, experiment=sim/*): 2,400 scenes at 256 px seen
# from approach heights and tilts, 2 processes (about 15 min on 2 loaded cores).
data-sim: install
	test -f $(DATA_DIR)/synthetic_sim_256/camera.json || $(VENV)/bin/pegg-synth --format jacquard --out $(DATA_DIR)/synthetic_sim_256 \
		--scenes 2400 --size 256 --seed 0 --objects 1-4 --background cluttered --object-set mixed \
		--camera-heights 0.25-0.55 --tilt 10 --workers 2 --overwrite

# The realistic training set of the real_* networks (conf/data/synthetic_real.yaml; about 7 min
# on 2 cores): the realistic preset's sensors, tables, bins and objects (docs/synthetic.md).
data-real: install
	test -f $(DATA_DIR)/synthetic_real_256/camera.json || $(VENV)/bin/pegg-synth --preset realistic \
		--out $(DATA_DIR)/synthetic_real_256 --scenes 1500 --size 256 --seed 0 --workers 2 --overwrite

# Train PEGG-Net briefly on the synthetic data, evaluate the best checkpoint, write pictures; then
# score the shipped PEGG-Net (pretrained:sim_pegg_rgbd) on the same held-out scenes, reading the
# stereo-like depth it was trained on.
# Each demo replaces the previous one: its two folders are cleared first (a run never writes
# into a folder that holds another run's records).
demo: data
	rm -rf $(DEMO_DIR)/train $(DEMO_DIR)/eval
	$(PY) train.py experiment=demo hydra.run.dir=$(DEMO_DIR)/train
	$(PY) eval.py ckpt_path=$(DEMO_DIR)/train/checkpoints/best.ckpt hydra.run.dir=$(DEMO_DIR)/eval
	rm -rf $(DEMO_DIR)/eval_shipped
	$(PY) eval.py ckpt_path=pretrained:sim_pegg_rgbd data.depth=stereo hydra.run.dir=$(DEMO_DIR)/eval_shipped
	@echo "demo pictures: $(DEMO_DIR)/eval/pictures.png  per-image results: $(DEMO_DIR)/eval/results.csv"
	@echo "the shipped PEGG-Net on the same held-out scenes: $(DEMO_DIR)/eval_shipped/summary.json"

test: install
	$(PY) -m pytest -q -m "not slow and not runtimes"
	$(PY) -m pytest -q -m "runtimes and not slow"

test-all: install
	$(PY) -m pytest -q -m "not runtimes"
	$(PY) -m pytest -q -m runtimes

# ruff (lint + format) everywhere; mypy over all of src/ (pyproject.toml [tool.mypy]).
# The same hooks run before each commit after `$(VENV)/bin/pre-commit install`.
lint: install
	$(VENV)/bin/ruff check src tests bench setup.py train.py eval.py
	$(VENV)/bin/ruff format --check src tests bench setup.py train.py eval.py
	$(VENV)/bin/mypy

# First this machine's CPU and the metric path / closed loop per backend and precision
# (bench/bench_cpu.py), then the older tables.
bench: install
	$(PY) bench/bench_cpu.py
	$(PY) bench/bench_models.py
	$(PY) bench/bench_precision.py
	$(PY) bench/bench_metric.py
	$(PY) bench/bench_loaders.py
	$(PY) bench/bench_synthetic.py
	$(PY) bench/bench_inference.py --repeats 3
	$(PY) bench/bench_sanity.py
	$(PY) bench/bench_startup.py

# On a machine with a CUDA GPU: training rates, loader against the step, inference latency and a
# short paper-recipe run, in one run of about 5 minutes (bench/bench_gpu.py; --device cpu --quick
# checks the same code on a CPU).
bench-gpu: install
	mkdir -p logs
	$(PY) bench/bench_gpu.py --out logs/bench_gpu.json

clean:
	rm -rf $(VENV) logs outputs multirun .pytest_cache
