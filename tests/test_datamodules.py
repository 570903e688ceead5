"""LightningDataModules: argument checks, held-out split as val and test, loaders, synthetic."""

from __future__ import annotations

import functools
import sys
import types

import lightning as L
import pytest
import torch
from datasets_fixtures import make_cornell, make_jacquard

from pegg.data.datamodules import CornellDataModule, JacquardDataModule, SyntheticDataModule
from pegg.errors import ConfigError, DataError


@pytest.fixture
def cornell_root(tmp_path):
    root = tmp_path / "cornell"
    make_cornell(root, count=10)
    return root


@pytest.fixture
def jacquard_root(tmp_path):
    root = tmp_path / "jacquard"
    make_jacquard(root, count=10, objects=5)
    return root


def test_cornell_held_out_split_is_both_validation_and_test(cornell_root):
    dm = CornellDataModule(cornell_root, input_size=32, batch_size=4)
    dm.setup("fit")
    assert (len(dm.train_dataset), len(dm.val_dataset), len(dm.test_dataset)) == (9, 1, 1)
    assert dm.val_dataset.samples == dm.test_dataset.samples
    assert [s.name for s in dm.test_dataset.samples] == ["pcd0109"]  # object-wise: last block
    assert dm.train_dataset.augment and not dm.val_dataset.augment
    assert dm.in_channels == 4


def test_cornell_fold_and_image_split_change_the_held_out_samples(cornell_root):
    fold = CornellDataModule(cornell_root, input_size=32, fold=1)
    fold.setup()
    assert [s.name for s in fold.test_dataset.samples] == ["pcd0100"]
    image = CornellDataModule(cornell_root, input_size=32, split="image", train_fraction=0.7)
    image.setup()
    names = [s.name for s in image.test_dataset.samples]
    assert len(names) == 3 and names != ["pcd0107", "pcd0108", "pcd0109"]


def test_cornell_separate_validation_is_cut_from_the_training_part(cornell_root):
    dm = CornellDataModule(cornell_root, input_size=32, train_fraction=0.8, val_as_test=False)
    dm.setup()
    train, val, test = (
        {s.name for s in d.samples} for d in (dm.train_dataset, dm.val_dataset, dm.test_dataset)
    )
    assert len(test) == 2 and len(val) == 2 and len(train) == 6
    assert not (train & val or train & test or val & test)


def test_cornell_prepare_data_derives_depth_files(cornell_root):
    dm = CornellDataModule(cornell_root, input_size=32)
    dm.prepare_data()
    assert len(list(cornell_root.glob("*/pcd*d.tiff"))) == 10


def test_train_loader_batches_and_fixed_epoch_length(cornell_root):
    dm = CornellDataModule(cornell_root, input_size=32, batch_size=4, batches_per_epoch=3)
    dm.setup("fit")
    loader = dm.train_dataloader()
    batches = list(loader)
    assert len(loader) == 3 and len(batches) == 3
    assert batches[0]["x"].shape == (4, 4, 32, 32) and len(batches[0]["rects"]) == 4
    assert len(list(dm.val_dataloader())) == 1


def test_describe_states_the_split_sizes(cornell_root):
    dm = CornellDataModule(cornell_root, input_size=32, modality="d")
    assert dm.describe().endswith("not set up yet")
    dm.setup()
    text = dm.describe()
    assert "object-wise split fold 0" in text and "d (1 channels)" in text
    assert "10 samples, train 9, val 1, test 1" in text


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"modality": "depth"}, "unknown modality 'depth'; expected one of: d, rgb, rgbd"),
        ({"input_size": 0}, "input_size must be a positive integer; got 0"),
        ({"input_size": 80}, r"input_size=80 is larger than the image .*pcd0100r\.png"),
        ({"split": "random"}, "unknown split 'random'; expected one of: object, image"),
        ({"fold": -1}, "fold must be a non-negative integer"),
        ({"train_fraction": 1.0}, r"train_fraction must be in \(0, 1\)"),
    ],
)
def test_cornell_arguments_are_checked_at_construction(cornell_root, kwargs, message):
    with pytest.raises(ValueError, match=message):
        CornellDataModule(cornell_root, **kwargs)


def test_missing_root_is_named_at_construction(tmp_path):
    with pytest.raises(DataError, match=r"nowhere does not exist.*pcdXXXXcpos"):
        CornellDataModule(tmp_path / "nowhere")
    with pytest.raises(DataError, match=r"nowhere does not exist.*grasps\.txt"):
        JacquardDataModule(tmp_path / "nowhere")


def test_jacquard_holds_out_the_last_sorted_files(jacquard_root):
    dm = JacquardDataModule(jacquard_root, input_size=32, depth="stereo", train_fraction=0.8)
    dm.setup()
    assert [s.name for s in dm.test_dataset.samples] == ["0_obj4", "1_obj4"]
    assert dm.val_dataset is dm.test_dataset
    assert dm.test_dataset.samples[0].depth_path.name == "0_obj4_stereo_depth.tiff"


def test_jacquard_limit_and_input_size_check(jacquard_root):
    dm = JacquardDataModule(jacquard_root, input_size=32, limit=4, train_fraction=0.5)
    dm.setup()
    assert dm.num_samples == 4 and len(dm.test_dataset) == 2
    with pytest.raises(ValueError, match=r"input_size=128 is larger than the image .*_RGB\.png"):
        JacquardDataModule(jacquard_root, input_size=128)
    with pytest.raises(ValueError, match="unknown depth 'fake'"):
        JacquardDataModule(jacquard_root, depth="fake")


def test_lightning_fit_runs_on_the_data_module(jacquard_root):
    class Tiny(L.LightningModule):
        def __init__(self):
            super().__init__()
            self.net = torch.nn.Conv2d(4, 4, 1)

        def training_step(self, batch, batch_idx):
            return torch.nn.functional.mse_loss(self.net(batch["x"]), batch["target"])

        def validation_step(self, batch, batch_idx):
            assert len(batch["rects"]) == batch["x"].shape[0]

        def configure_optimizers(self):
            return torch.optim.SGD(self.parameters(), lr=0.01)

    dm = JacquardDataModule(jacquard_root, input_size=32, batch_size=2, batches_per_epoch=2)
    trainer = L.Trainer(
        max_epochs=2,
        accelerator="cpu",
        logger=False,
        enable_checkpointing=False,
        enable_progress_bar=False,
        enable_model_summary=False,
    )
    trainer.fit(Tiny(), datamodule=dm)
    assert trainer.global_step == 4


# --- synthetic -----------------------------------------------------------------------------------


@pytest.fixture
def fake_generator(monkeypatch):
    """Stands in for ``pegg.data.synthetic``: writes a tiny dataset in the real layout."""
    calls = []

    def dataset_exists(fmt, root):
        return (root / "done").exists()

    def generate_dataset(fmt, out, scenes, seed, size, objects, background, progress, **options):
        calls.append(
            {
                "fmt": fmt,
                "scenes": scenes,
                "seed": seed,
                "size": size,
                "objects": objects,
                "background": background,
                **options,
            }
        )
        if fmt == "jacquard":
            make_jacquard(out, count=scenes, size=size)
        else:
            make_cornell(out, count=scenes)
        (out / "done").touch()

    module = types.ModuleType("pegg.data.synthetic")
    module.dataset_exists, module.generate_dataset = dataset_exists, generate_dataset
    monkeypatch.setitem(sys.modules, "pegg.data.synthetic", module)
    return calls


def test_synthetic_jacquard_is_generated_once_then_loaded_like_jacquard(tmp_path, fake_generator):
    root = tmp_path / "synthetic"
    kwargs = {"input_size": 32, "modality": "d", "batch_size": 2}
    dm = SyntheticDataModule(
        root, format="jacquard", scenes=10, seed=4, size=64, objects=[1, 2], **kwargs
    )
    assert dm.describe().endswith("not prepared yet") and dm.in_channels == 1
    dm.prepare_data()
    dm.prepare_data()
    assert fake_generator == [
        {
            "fmt": "jacquard",
            "scenes": 10,
            "seed": 4,
            "size": 64,
            "objects": (1, 2),
            "background": "cluttered",
            "views": None,
            "workers": 1,
            "overwrite": False,
        }
    ]
    dm.setup("fit")
    plain = JacquardDataModule(root, seed=4, **kwargs)
    plain.setup("fit")
    assert [s.name for s in dm.test_dataset.samples] == [s.name for s in plain.test_dataset.samples]
    assert torch.equal(
        next(iter(dm.train_dataloader()))["x"], next(iter(plain.train_dataloader()))["x"]
    )
    assert "JacquardDataModule" in dm.describe()


def test_synthetic_cornell_derives_depth_like_cornell(tmp_path, fake_generator):
    root = tmp_path / "synthetic"
    dm = SyntheticDataModule(root, format="cornell", scenes=4, input_size=32)
    dm.prepare_data()
    dm.setup()
    assert len(list(root.glob("*/pcd*d.tiff"))) == 4 and dm.train_dataset.input_size == 32


def test_synthetic_arguments_are_checked_before_generation(tmp_path, fake_generator):
    with pytest.raises(TypeError, match="JacquardDataModule has no argument fold"):
        SyntheticDataModule(tmp_path, format="jacquard", fold=1)
    with pytest.raises(ValueError, match=r"input_size=480 is larger than the synthetic images"):
        SyntheticDataModule(tmp_path, size=320, input_size=480)
    with pytest.raises(ValueError, match="unknown synthetic format 'coco'"):
        SyntheticDataModule(tmp_path, format="coco")
    assert fake_generator == []


def test_a_preset_generates_exactly_what_pegg_synth_generates_with_it(tmp_path, monkeypatch):
    from pegg.cli import synth
    from pegg.data.synthetic import generation_arguments, generator

    calls = []
    report = types.SimpleNamespace(summary=str)

    @functools.wraps(generator.generate_dataset)  # generation_arguments reads its signature
    def recorded(**arguments):
        calls.append(arguments)
        return report

    # the command imports the generator when it runs (its --help loads no torch)
    monkeypatch.setattr(generator, "generate_dataset", recorded)
    synth.main(["--preset", "realistic", "--out", str(tmp_path), "--scenes", "30", "--size", "256"])
    dm = SyntheticDataModule(tmp_path, preset="realistic", scenes=30, size=256, input_size=128)
    assert generation_arguments(**dm.generation_arguments()) == generation_arguments(**calls[0])
    assert (dm.objects, dm.camera_heights, dm.tilt) == ((1, 5), (0.35, 0.8), 15.0)
    with pytest.raises(ConfigError, match=r"data.preset='nope' is not a pegg-synth preset"):
        SyntheticDataModule(tmp_path, preset="nope")
    with pytest.raises(ConfigError, match=r"generates the jacquard layout; set data.format"):
        SyntheticDataModule(tmp_path, format="cornell", preset="realistic")
