"""The real configs compose through Hydra's compose API and build the objects they name."""

from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate
from omegaconf import OmegaConf

from pegg.cli.common import CONFIG_DIR
from pegg.models import available_models

GROUPS = [
    "model",
    "data",
    "loss",
    "modality",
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
        cfg = compose_train([f"{group}={option}"])
        OmegaConf.resolve(cfg)  # every interpolation resolves


def test_input_channels_follow_from_the_modality_in_the_module():
    for modality, channels in [("d", 1), ("rgb", 3), ("rgbd", 4)]:
        cfg = compose_train([f"modality={modality}", "model=grconvnet"])
        assert "in_channels" not in cfg.model and cfg.module.modality == modality
        module = instantiate(cfg.module)
        assert module.hparams.model["in_channels"] == channels
        assert module.net.in_channels == channels


def test_an_in_channels_contradicting_the_modality_is_refused():
    from pegg.training.checks import ConfigError, validate_train_config

    cfg = compose_train(["modality=d", "+model.in_channels=4", "data.root=/"])
    with pytest.raises(ConfigError, match=r"model.in_channels=4 contradicts data.modality='d'"):
        validate_train_config(cfg)


def test_the_configs_need_no_custom_resolver():
    """Every config resolves with OmegaConf's own resolvers (no import needed first)."""
    for path in sorted(Path(CONFIG_DIR).rglob("*.yaml")):
        assert "${pegg." not in path.read_text(), path


def test_knob_groups_set_model_values_and_the_input_size_is_a_plain_key():
    cfg = compose_train(
        ["activation=relu", "downsampling=maxpool", "loss=mse", "data.input_size=480"]
    )
    assert (cfg.model.activation, cfg.model.downsampling) == ("relu", "maxpool")
    assert cfg.loss.name == "mse" and cfg.data.input_size == 480
    assert not (Path(CONFIG_DIR) / "input_size").exists()


def test_command_line_values_override_groups():
    cfg = compose_train(
        [
            "budget=cpu",
            "data.input_size=96",
            "data.batch_size=3",
            "data.root=/somewhere",
            "trainer.max_epochs=2",
        ]
    )
    assert (cfg.data.input_size, cfg.data.batch_size, cfg.data.root) == (96, 3, "/somewhere")
    assert cfg.trainer.max_epochs == 2


@pytest.mark.parametrize("budget", options("budget"))
def test_a_budget_sets_the_schedule_and_never_the_input_size(budget):
    assert compose_train([f"budget={budget}"]).data.input_size == 224  # the data default
    assert compose_train([f"budget={budget}", "data.input_size=96"]).data.input_size == 96
    assert compose_train(["experiment=demo", f"budget={budget}"]).data.input_size == 128


def test_the_demo_experiment_trains_pegg_net_at_128_px_for_9_epochs():
    cfg = compose_train(["experiment=demo"])
    assert (cfg.model.name, cfg.data.modality, cfg.data.input_size) == ("pegg", "rgbd", 128)
    assert (cfg.trainer.max_epochs, cfg.data.batches_per_epoch, cfg.data.batch_size) == (9, 30, 8)
    assert cfg.trainer.precision == "auto" and cfg.task_name == "demo"  # pegg.cpu decides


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


def test_cpu_trainer_lets_the_cpu_choose_its_precision_and_uses_channels_last():
    cfg = compose_train(["trainer=cpu"])
    assert cfg.trainer.precision == "auto" and cfg.channels_last is True


def test_ddp_trainer_and_slurm_launcher_configs():
    cfg = compose_train(["trainer=ddp", "hydra/launcher=slurm"], hydra_cfg=True)
    assert cfg.trainer.strategy == "ddp" and cfg.trainer.sync_batchnorm is True
    assert cfg.hydra.launcher._target_.endswith("SlurmLauncher")
    assert cfg.hydra.launcher.tasks_per_node == cfg.hydra.launcher.gpus_per_node


@pytest.mark.parametrize("name", available_models())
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
