"""The paper's rows as named experiments (``conf/experiment/paper/``) with the official recipe
(``budget=paper``): each composes, builds its GraspModule, and its optimiser and schedule give the
recipe's learning rate at every epoch; the figures agree with the sweeps and the README."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import pytest
import torch
import yaml
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate
from omegaconf import OmegaConf

from pegg.cli.common import CONFIG_DIR

REPO = Path(__file__).resolve().parents[1]
PAPER = Path(CONFIG_DIR) / "experiment" / "paper"
EXPERIMENTS = sorted(p.stem for p in PAPER.glob("*.yaml"))
#: The paper's rows (docs/protocol.md, published figures): name -> accuracy %.
ROWS = {
    "cornell_d_224": 94.4,
    "cornell_rgbd_224": 98.9,
    "cornell_d_304": 93.3,
    "cornell_rgbd_304": 94.4,
    "cornell_d_320": 94.4,
    "cornell_rgbd_320": 96.6,
    "cornell_d_480": 87.6,
    "cornell_rgbd_480": 91.0,
    "jacquard_d_480": 93.8,
    "jacquard_rgbd_480": 92.7,
    "ggcnn_cornell_rgbd_480": 74.2,
    "ggcnn2_cornell_rgbd_480": 88.8,
    "grconvnet_cornell_rgbd_480": 70.8,
    "grconvnet_jacquard_d_480": 93.7,
    "grconvnet_jacquard_rgbd_480": 94.6,
    "ggcnn2_jacquard_d_480": 84.0,
}


def compose_experiment(name: str, *overrides: str):
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        cfg = compose(
            "train",
            [f"experiment=paper/{name}", "paths.output_dir=/tmp/pegg-paper", *overrides],
        )
    OmegaConf.resolve(cfg)
    return cfg


def parts(name: str) -> tuple[str, str, str, int]:
    """``grconvnet_jacquard_d_480`` -> ``("grconvnet", "jacquard", "d", 480)``; PEGG-Net rows
    have no model prefix."""
    *model, dataset, modality, size = name.split("_")
    return (model[0] if model else "pegg"), dataset, modality, int(size)


def lr_at(module, epochs: int) -> float:
    """The learning rate of epoch ``epochs`` (counted from 0) after the schedule's steps."""
    config = module.configure_optimizers()
    optimizer, scheduler = config["optimizer"], config["lr_scheduler"]["scheduler"]
    assert config["lr_scheduler"]["interval"] == "epoch"
    for _ in range(epochs):
        optimizer.step()
        scheduler.step()
    return optimizer.param_groups[0]["lr"]


def test_every_row_of_the_papers_tables_is_an_experiment():
    assert EXPERIMENTS == sorted(ROWS)


@pytest.mark.parametrize("name", sorted(ROWS))
def test_experiment_composes_with_the_official_settings(name):
    model, dataset, modality, size = parts(name)
    cfg = compose_experiment(name)
    assert (cfg.model.name, cfg.data.modality, cfg.data.input_size) == (model, modality, size)
    assert cfg.data._target_.endswith(f"{dataset.title()}DataModule")
    assert (cfg.data.batch_size, cfg.data.batches_per_epoch, cfg.trainer.max_epochs) == (
        8,
        1000,
        50,
    )
    assert cfg.data.train_fraction == 0.9
    if dataset == "cornell":
        assert (cfg.data.augment, cfg.data.split, cfg.data.seed) == (True, "object", 10)
    else:
        assert cfg.data.augment is False
    assert cfg.paper.accuracy == ROWS[name]


@pytest.mark.parametrize("name", sorted(ROWS))
def test_optimiser_and_schedule_are_the_recipe(name):
    _, _, modality, _ = parts(name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        module = instantiate(compose_experiment(name).module, _convert_="all")
    optimizer = module.configure_optimizers()["optimizer"]
    assert isinstance(optimizer, torch.optim.Adam)
    lr = 1e-2 if modality == "rgbd" else 1e-3
    # the lineage drops the rate before its (1-based) epochs 25 and 40: Lightning's 24 and 39
    drops = [25, 40] if modality == "rgbd" else [40]
    for epoch in (0, 23, 24, 25, 38, 39, 40, 49):
        expected = lr * 0.1 ** sum(epoch + 1 >= d for d in drops)
        assert lr_at(module, epoch) == pytest.approx(expected, rel=1e-9), epoch
    assert [lr_at(module, e) for e in (0, 25, 40)] == pytest.approx(
        [1e-2, 1e-3, 1e-4] if modality == "rgbd" else [1e-3, 1e-3, 1e-4]
    )


def test_paper_budget_follows_the_modality_a_sweep_sets():
    for modality, lr, milestones in [
        ("d", 1e-3, [39]),
        ("rgb", 1e-3, [39]),
        ("rgbd", 1e-2, [24, 39]),
    ]:
        with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
            cfg = compose(
                "train", ["budget=paper", f"modality={modality}", "paths.output_dir=/tmp/pegg"]
            )
        assert (cfg.module.lr, list(cfg.module.lr_milestones), cfg.module.lr_gamma) == (
            lr,
            milestones,
            0.1,
        )


def test_command_line_overrides_an_experiments_settings():
    cfg = compose_experiment("cornell_rgbd_224", "module.lr=0.005", "data.input_size=96")
    assert (cfg.module.lr, cfg.data.input_size) == (0.005, 96)


def test_figures_agree_with_the_sweeps_published_tables():
    def published(sweep: str) -> dict:
        callbacks = yaml.safe_load((Path(CONFIG_DIR) / "sweep" / f"{sweep}.yaml").read_text())[
            "hydra"
        ]
        return callbacks["callbacks"]["results"]["published"]

    sizes, baselines = published("input_size"), published("baselines")
    for name, figure in ROWS.items():
        model, dataset, modality, size = parts(name)
        if dataset == "cornell" and model == "pegg":
            assert sizes[str(size)][modality] == figure, name
        if dataset == "cornell" and size == 480 and modality == "rgbd":
            assert baselines[model]["480"] == figure, name


def test_the_sweeps_page_lists_every_experiment_with_its_command_and_figure():
    page = (REPO / "docs" / "sweeps.md").read_text()
    for name, figure in ROWS.items():
        row = re.search(rf"^\| `paper/{name}` \|.*$", page, re.MULTILINE)
        assert row, f"docs/sweeps.md has no row for paper/{name}"
        assert f"experiment=paper/{name}" in row[0] and f"| {figure:.1f} |" in row[0], row[0]


def test_milestones_must_increase_and_exclude_lr_step():
    from pegg.training.module import GraspModule

    model = {"name": "ggcnn"}
    with pytest.raises(ValueError, match=r"lr_milestones=\[39, 24\]: give increasing epochs"):
        GraspModule(model, lr_milestones=[39, 24])
    with pytest.raises(ValueError, match="not together with lr_step=10"):
        GraspModule(model, lr_milestones=[24], lr_step=10)
    module = GraspModule(model, lr=1e-2, lr_milestones=[2], lr_gamma=0.1)
    assert module.hparams.lr_milestones == [2]
    assert [lr_at(module, e) for e in (0, 1, 2, 3)] == pytest.approx([1e-2, 1e-2, 1e-3, 1e-3])


def test_a_smoke_budget_on_the_command_line_replaces_the_recipe_for_a_quick_check():
    cfg = compose_experiment("cornell_rgbd_224", "budget=smoke")
    assert (cfg.trainer.max_epochs, cfg.data.batches_per_epoch) == (1, 2)
    assert (cfg.data.input_size, cfg.model.name, cfg.paper.accuracy) == (224, "pegg", 98.9)
