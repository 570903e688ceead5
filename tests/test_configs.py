"""The real configs compose through Hydra's compose API and build the objects they name."""

from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate
from omegaconf import OmegaConf

import pegg.training.resolvers  # noqa: F401
from pegg.cli.common import CONFIG_DIR, quote_numeric_choices

GROUPS = [
    "model",
    "data",
    "loss",
    "modality",
    "input_size",
    "activation",
    "downsampling",
    "ablation",
    "trainer",
    "logger",
    "callbacks",
    "budget",
    "experiment",
]


def options(group: str) -> list[str]:
    return sorted(p.stem for p in (Path(CONFIG_DIR) / group).glob("*.yaml"))


def compose_train(overrides=(), hydra_cfg=False):
    """Compose ``train.yaml``; outside a Hydra run the output folder must be given."""
    overrides = list(overrides)
    if not any(o.startswith("paths.output_dir=") for o in overrides):
        overrides.append("paths.output_dir=/tmp/pegg-test-output")
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        return compose("train", overrides=overrides, return_hydra_config=hydra_cfg)


@pytest.mark.parametrize("group", GROUPS)
def test_every_option_of_every_group_composes(group):
    assert options(group), f"conf/{group} has no options"
    for option in options(group):
        cfg = compose_train(quote_numeric_choices([f"{group}={option}"]))
        OmegaConf.resolve(cfg)  # every interpolation resolves


def test_channels_follow_from_modality_and_are_set_once():
    for modality, channels in [("d", 1), ("rgb", 3), ("rgbd", 4)]:
        cfg = compose_train([f"modality={modality}", "model=grconvnet"])
        assert cfg.model.in_channels == channels and cfg.data.modality == modality
        assert cfg.module.model.in_channels == channels


def test_knob_groups_set_model_and_data_values():
    cfg = compose_train(["activation=relu", "downsampling=maxpool", "loss=mse", "input_size='480'"])
    assert (cfg.model.activation, cfg.model.downsampling) == ("relu", "maxpool")
    assert cfg.loss.name == "mse" and cfg.data.input_size == 480


def test_command_line_values_override_groups():
    cfg = compose_train(
        [
            "input_size='480'",
            "data.input_size=96",
            "data.batch_size=3",
            "data.root=/somewhere",
            "trainer.max_epochs=2",
        ]
    )
    assert (cfg.data.input_size, cfg.data.batch_size, cfg.data.root) == (96, 3, "/somewhere")
    assert cfg.trainer.max_epochs == 2


def test_numeric_group_choices_are_quoted_for_hydra():
    assert quote_numeric_choices(
        ["input_size=480", "input_size=224,480", "data.input_size=96"]
    ) == ["input_size='480'", "input_size='224','480'", "data.input_size=96"]


def test_ablation_combinations_set_all_three_knobs():
    expected = {
        "maxpool_mish_smoothl1": ("maxpool", "mish", "smooth_l1"),
        "strided_relu_smoothl1": ("strided", "relu", "smooth_l1"),
        "strided_mish_mse": ("strided", "mish", "mse"),
        "strided_mish_smoothl1": ("strided", "mish", "smooth_l1"),
    }
    assert set(options("ablation")) == set(expected)
    for name, (down, act, loss) in expected.items():
        cfg = compose_train([f"ablation={name}"])
        assert (cfg.model.downsampling, cfg.model.activation, cfg.loss.name) == (down, act, loss)


def test_wandb_logger_is_offline_and_keeps_a_csv_log():
    cfg = compose_train()
    assert cfg.logger.wandb.offline is True
    assert "csv" in cfg.logger


def test_cpu_trainer_uses_bf16_and_channels_last():
    cfg = compose_train(["trainer=cpu"])
    assert cfg.trainer.precision == "bf16-mixed" and cfg.channels_last is True


def test_ddp_trainer_and_slurm_launcher_configs():
    cfg = compose_train(["trainer=ddp", "hydra/launcher=slurm"], hydra_cfg=True)
    assert cfg.trainer.strategy == "ddp" and cfg.trainer.sync_batchnorm is True
    assert cfg.hydra.launcher._target_.endswith("SlurmLauncher")
    assert cfg.hydra.launcher.tasks_per_node == cfg.hydra.launcher.gpus_per_node


@pytest.mark.parametrize("name", ["pegg", "ggcnn", "ggcnn2", "grconvnet"])
def test_module_instantiates_with_the_right_network(name):
    from pegg.models import count_parameters

    cfg = compose_train([f"model={name}", "modality=rgbd"])
    module = instantiate(cfg.module)
    expected = {"pegg": 1_384_324, "ggcnn": 70_196, "ggcnn2": 72_484, "grconvnet": 1_900_900}
    assert count_parameters(module.net) == expected[name]
    assert module.hparams.modality == "rgbd"


def test_datamodules_instantiate(tmp_path):
    for data in ["cornell", "jacquard", "synthetic"]:
        cfg = compose_train([f"data={data}", f"data.root={tmp_path}"])
        assert cfg.data._target_.startswith("pegg.data.datamodules.")


def test_callbacks_and_loggers_instantiate(tmp_path):
    from pegg.training.run import instantiate_group

    cfg = compose_train([f"paths.output_dir={tmp_path}", "logger=csv"])
    callbacks = instantiate_group(cfg.callbacks)
    names = {type(c).__name__ for c in callbacks}
    assert {"ModelCheckpoint", "GraspImageLogger", "NetworkSummary"} <= names
    assert [type(x).__name__ for x in instantiate_group(cfg.logger)] == ["CSVLogger"]
