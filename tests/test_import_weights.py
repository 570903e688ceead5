"""Specification of the import of released weights (``pegg.models.released``,
``pegg.training.import_weights``, ``pegg-import``): files in every released format, written here
from stand-ins of the original networks with random weights, give pegg networks with the
originals' outputs; bad files are one line naming the file, and nothing is written."""

from __future__ import annotations

import hashlib
import random
import sys
import types
import warnings
from pathlib import Path

import pytest
import released_originals as originals
import torch

from pegg.card import CARD_KEY
from pegg.cli.import_weights import main as pegg_import
from pegg.models import ReleasedWeightsError, available_models, count_parameters, read_released
from pegg.models.released import ORIGINAL_LAYERS, RELEASED_MODELS
from pegg.scale import SCALE_KEY, TrainingScale, cornell_scale, jacquard_scale
from pegg.training.checkpoint import load_module, save_checkpoint
from pegg.training.checks import ConfigError
from pegg.training.import_weights import IMPORT_KEY, import_weights

SIDES = {"pegg": 32, "grconvnet": 32, "ggcnn": 48, "ggcnn2": 32}  # output side = input side


@pytest.fixture(autouse=True)
def original_modules(monkeypatch):
    """The originals' module paths exist only inside each test; errors are one line (no
    tracebacks asked for)."""
    originals.register_originals(monkeypatch)
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)
    originals.UNPICKLED.clear()


def save(obj, path: Path, legacy: bool = False) -> Path:
    """``torch.save`` as the releases did: zip (torch >= 1.6) or legacy (``legacy=True``)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with warnings.catch_warnings():  # legacy saving looks for source code the stand-ins lack
        warnings.simplefilter("ignore")
        torch.save(obj, path, _use_new_zipfile_serialization=not legacy)
    return path


def original(name: str, in_channels: int, **options) -> torch.nn.Module:
    torch.manual_seed(in_channels)
    make = {
        "pegg": originals.PEGG_NET,
        "grconvnet": originals.GenerativeResnet,
        "ggcnn": originals.GGCNN,
        "ggcnn2": originals.GGCNN2,
    }[name]
    return originals.randomise(make(input_channels=in_channels, **options), seed=in_channels)


def assert_same_outputs(reference: torch.nn.Module, ours: torch.nn.Module, side: int) -> None:
    in_channels = next(iter(reference.parameters())).shape[1]
    x = torch.randn(2, in_channels, side, side, generator=torch.Generator().manual_seed(1))
    with torch.no_grad():
        expected, got = reference.eval()(x), ours.eval()(x)
    assert len(got) == len(expected) == 4
    for e, g in zip(expected, got, strict=True):
        assert g.shape == e.shape == (2, 1, side, side)
        assert float((g - e).norm() / e.norm()) < 1e-5


# --- every released format gives the original's outputs ------------------------------------


@pytest.mark.parametrize("in_channels", [1, 3, 4])
def test_pegg_statedict_file_gives_the_original_outputs(in_channels, tmp_path):
    net = original("pegg", in_channels)
    released = read_released(save(net.state_dict(), tmp_path / "epoch_12_iou_0.97_statedict.pt"))
    assert released.model == {
        "name": "pegg",
        "in_channels": in_channels,
        "activation": "mish",
        "downsampling": "strided",
    }
    assert released.format == "torch zip file, state dict"
    assert_same_outputs(net, released.build(), SIDES["pegg"])


@pytest.mark.parametrize("legacy", [False, True], ids=["zip", "legacy"])
def test_pegg_whole_pickled_network_gives_the_original_outputs(legacy, tmp_path):
    net = original("pegg", 4)
    released = read_released(save(net, tmp_path / "epoch_12_iou_0.97", legacy))
    assert released.original == "models.peggnet.PEGG_NET"
    assert released.container == ("legacy" if legacy else "zip")
    assert_same_outputs(net, released.build(), SIDES["pegg"])


@pytest.mark.parametrize(
    ("channel_size", "dropout", "in_channels"),
    [(16, True, 4), (32, False, 1), (32, True, 3), (16, False, 4)],
)
def test_grconvnet_legacy_pickle_gives_the_original_outputs_and_options(
    channel_size, dropout, in_channels, tmp_path
):
    net = original("grconvnet", in_channels, channel_size=channel_size, dropout=dropout, prob=0.1)
    path = save(net, tmp_path / "epoch_30_iou_0.97", legacy=True)
    assert path.read_bytes()[:2] == b"\x80\x02"  # a pickle (the magic number), not a zip
    released = read_released(path)
    assert released.model == {
        "name": "grconvnet",
        "in_channels": in_channels,
        "channel_size": channel_size,
        "dropout": 0.1 if dropout else 0.0,
    }
    assert released.format == (
        "torch legacy (pre-1.6) file, pickled inference.models.grconvnet3.GenerativeResnet"
    )
    assert_same_outputs(net, released.build(), SIDES["grconvnet"])


def test_grconvnet_state_dict_cannot_tell_dropout_and_imports_without_it(tmp_path):
    net = original("grconvnet", 4, channel_size=32, dropout=True, prob=0.1)
    released = read_released(save(net.state_dict(), tmp_path / "grconvnet.pt"))
    assert released.model["dropout"] == 0.0 and released.model["channel_size"] == 32
    assert_same_outputs(net, released.build(), SIDES["grconvnet"])


@pytest.mark.parametrize("name", ["ggcnn", "ggcnn2"])
@pytest.mark.parametrize("legacy", [False, True], ids=["zip", "legacy"])
@pytest.mark.parametrize("in_channels", [1, 4])
def test_ggcnn_state_dicts_give_the_original_outputs(name, legacy, in_channels, tmp_path):
    net = original(name, in_channels)
    released = read_released(save(net.state_dict(), tmp_path / f"{name}.pt", legacy))
    assert released.model == {"name": name, "in_channels": in_channels}
    assert_same_outputs(net, released.build(), SIDES[name])


def test_storages_of_a_gpu_written_file_are_read_to_the_cpu(tmp_path):
    net = original("grconvnet", 4, channel_size=16)
    path = save(net, tmp_path / "epoch_30_iou_0.97", legacy=True)
    data = path.read_bytes()
    assert data.count(b"ctorch\nFloatStorage\n") == 1  # one GLOBAL, memoised afterwards
    path.write_bytes(data.replace(b"ctorch\nFloatStorage\n", b"ctorch.cuda\nFloatStorage\n"))
    assert_same_outputs(net, read_released(path).build(), SIDES["grconvnet"])


def test_released_ch16_grconvnet_has_the_published_parameter_count(tmp_path):
    # trained-models/cornell-randsplit-rgbd-grconvnet3-drop1-ch16/arch.txt: 479,156 parameters
    net = original("grconvnet", 4, channel_size=16, dropout=True, prob=0.1)
    built = read_released(save(net, tmp_path / "epoch_30_iou_0.97", legacy=True)).build()
    assert count_parameters(built) == count_parameters(net) == 479_156


def test_every_pegg_tensor_has_exactly_one_original_layer():
    for name, layers in ORIGINAL_LAYERS.items():
        originals_ = [o for o, _ in layers]
        assert len(set(originals_)) == len(originals_), name
    assert set(ORIGINAL_LAYERS) == set(RELEASED_MODELS) == set(available_models())


def test_original_classes_are_never_instantiated_by_the_import(tmp_path):
    path = save(original("pegg", 1), tmp_path / "net")
    torch.load(path, weights_only=False)  # torch itself runs the classes' code ...
    assert "PEGG_NET" in originals.UNPICKLED
    originals.UNPICKLED.clear()
    read_released(path)  # ... the import never does
    assert originals.UNPICKLED == []


# --- the GraspModule, the checkpoint and the command line ----------------------------------


def test_release_folder_name_gives_pegg_modality_and_input_size(tmp_path):
    folder = tmp_path / "220216_1426_peggnet_cornell_rgbd_224"
    path = save(original("pegg", 4).state_dict(), folder / "epoch_36_iou_0.99_statedict.pt")
    module = import_weights(path)
    assert (module.hparams.modality, module.hparams.input_size) == ("rgbd", 224)
    assert module.imported_from["input_size_from"] == "the release folder's name"
    assert module.imported_from["folder_dataset"] == "cornell"
    assert module.training_scale == cornell_scale()  # the lineage's nominal value


def test_scale_is_the_folders_datasets_nominal_or_given_and_read_back(tmp_path, capsys):
    folder = tmp_path / "220216_1426_peggnet_jacquard_d_224"
    path = save(original("pegg", 1).state_dict(), folder / "epoch_36_iou_0.99_statedict.pt")
    assert import_weights(path).training_scale == jacquard_scale(224)
    out = tmp_path / "given.ckpt"
    assert pegg_import([str(path), "--out", str(out), "--scale", "0.0011"]) == 0
    assert "scale 1.1 mm/px (1.1-1.1 mm/px; given with --scale)" in capsys.readouterr().out
    assert torch.load(out, weights_only=True)[CARD_KEY][SCALE_KEY]["m_per_px"] == 0.0011
    assert load_module(out).training_scale == TrainingScale.given(0.0011, "given with --scale")
    assert pegg_import([str(path), "--out", str(tmp_path / "bad.ckpt"), "--scale", "-1"]) == 2
    assert "pegg: scale error: scale -1.0: expected metres per pixel > 0" in capsys.readouterr().err
    assert not (tmp_path / "bad.ckpt").exists()


def test_input_size_defaults_to_the_original_training_script_and_can_be_given(tmp_path):
    path = save(original("grconvnet", 1).state_dict(), tmp_path / "grconvnet.pt")
    assert import_weights(path).hparams.input_size == 224
    assert (import_weights(path, input_size=300).hparams.input_size) == 300
    with pytest.raises(ConfigError, match="input_size=100 does not suit model 'pegg'"):
        import_weights(save(original("pegg", 1).state_dict(), tmp_path / "p.pt"), input_size=100)


def test_modality_follows_the_input_channels_and_a_mismatch_is_refused(tmp_path):
    path = save(original("ggcnn2", 3).state_dict(), tmp_path / "ggcnn2.pt")
    assert import_weights(path).hparams.modality == "rgb"
    with pytest.raises(ConfigError, match="modality='rgbd' has 4 input channels but the network"):
        import_weights(path, modality="rgbd")


def test_imported_checkpoint_loads_like_a_trained_one(tmp_path):
    net = original("grconvnet", 4, channel_size=16, dropout=True, prob=0.1)
    src = save(net, tmp_path / "cornell-randsplit-rgbd-grconvnet3-drop1-ch16" / "epoch_30", True)
    out = tmp_path / "ckpt" / "grconvnet.ckpt"
    assert pegg_import([str(src), "--out", str(out)]) == 0

    checkpoint = torch.load(out, map_location="cpu", weights_only=True)  # plain data only
    assert checkpoint[IMPORT_KEY] == {
        "source": str(src.resolve()),
        "sha256": hashlib.sha256(src.read_bytes()).hexdigest(),
        "format": "torch legacy (pre-1.6) file, pickled "
        "inference.models.grconvnet3.GenerativeResnet",
        "network": "GR-ConvNet",
        "input_size_from": "the original training script's default",
        "folder_dataset": "cornell",
        "folder_split": "randsplit",
        "folder_modality": "rgbd",
    }
    module = load_module(out)
    assert module.hparams.model == {
        "name": "grconvnet",
        "in_channels": 4,
        "channel_size": 16,
        "dropout": 0.1,
    }
    assert (module.hparams.modality, module.hparams.input_size) == ("rgbd", 224)
    assert_same_outputs(net, module.net, SIDES["grconvnet"])
    assert list(out.parent.iterdir()) == [out]  # no temporary file left


def test_imported_checkpoint_drives_the_closed_loop_grasper(tmp_path):
    from pegg.camera import PinholeCamera
    from pegg.control import ClosedLoopGrasper

    net = original("pegg", 1)
    src = save(net, tmp_path / "220216_1426_peggnet_jacquard_d_480" / "epoch_40_iou_0.93")
    out = tmp_path / "pegg.ckpt"
    assert pegg_import([str(src), "--out", str(out)]) == 0
    grasper = ClosedLoopGrasper.from_checkpoint(out, PinholeCamera.from_fov(96, 96, 40.0))
    assert (grasper.modality, grasper.input_size) == ("d", 480)
    assert_same_outputs(net, grasper.predictor.network.net, SIDES["pegg"])


def test_imported_checkpoint_is_scored_by_eval(tmp_path):
    from datasets_fixtures import make_jacquard
    from hydra import compose, initialize_config_dir

    from pegg.cli.common import CONFIG_DIR
    from pegg.evaluation import evaluate

    root = tmp_path / "jacquard"
    make_jacquard(root, count=10, size=96)
    src = save(original("ggcnn2", 4).state_dict(), tmp_path / "ggcnn2.pt")
    out = tmp_path / "ggcnn2.ckpt"
    assert pegg_import([str(src), "--out", str(out), "--input-size", "64"]) == 0
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        cfg = compose(
            "eval",
            [
                f"ckpt_path={out}",
                "data=jacquard",
                f"data.root={root}",
                "data.num_workers=0",
                f"paths.output_dir={tmp_path / 'eval'}",
                "num_pictures=1",
            ],
        )
    summary = evaluate(cfg)
    assert (summary["model"], summary["modality"], summary["input_size"]) == ("ggcnn2", "rgbd", 64)
    assert summary["images"] == 1 and 0.0 <= summary["accuracy"] <= 1.0


def test_existing_output_is_kept_unless_forced(tmp_path, capsys):
    src = save(original("ggcnn", 1).state_dict(), tmp_path / "ggcnn.pt")
    out = tmp_path / "net.ckpt"
    out.write_text("precious")
    assert pegg_import([str(src), "--out", str(out)]) == 2
    assert (
        capsys.readouterr().err
        == f"pegg: configuration error: --out {out} exists; pass --force to overwrite it\n"
    )
    assert out.read_text() == "precious"
    assert pegg_import([str(src), "--out", str(out), "--force"]) == 0
    assert load_module(out).hparams.model == {"name": "ggcnn", "in_channels": 1}


def test_output_folder_is_refused_and_save_checkpoint_never_overwrites(tmp_path, capsys):
    src = save(original("ggcnn", 1).state_dict(), tmp_path / "g.pt")
    assert pegg_import([str(src), "--out", str(tmp_path)]) == 2
    assert "is a folder; give the checkpoint's file name" in capsys.readouterr().err
    out = tmp_path / "net.ckpt"
    out.write_text("precious")
    with pytest.raises(FileExistsError, match="exists; not overwritten"):
        save_checkpoint(import_weights(src), out)
    assert out.read_text() == "precious"


# --- bad input: one line naming the file, nothing written ----------------------------------


def _whole_zip(tmp_path):
    return save(original("ggcnn", 1), tmp_path / "whole.pt")


def _whole_legacy(tmp_path):
    return save(original("grconvnet", 1, channel_size=16), tmp_path / "whole_legacy", True)


def _truncated(make):
    def write(tmp_path):
        path = make(tmp_path)
        path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
        return path

    return write


def _random_bytes(tmp_path):
    tmp_path.mkdir(parents=True, exist_ok=True)
    path = tmp_path / "random.pt"
    path.write_bytes(random.Random(0).randbytes(4096))
    return path


def _unknown_network(tmp_path):
    return save(torch.nn.Sequential(torch.nn.Linear(3, 4)).state_dict(), tmp_path / "mlp.pt")


def _missing_tensor(tmp_path):
    state = original("pegg", 1).state_dict()
    del state["de_conv2.conv.1.running_var"]
    return save(state, tmp_path / "pegg_missing.pt")


def _lfs_pointer(tmp_path):
    tmp_path.mkdir(parents=True, exist_ok=True)
    path = tmp_path / "epoch_30_iou_0.97"
    path.write_text("version https://git-lfs.github.com/spec/v1\noid sha256:0\nsize 7640481\n")
    return path


BAD_FILES = {
    "git lfs pointer": (_lfs_pointer, "a Git LFS pointer, not the weights; fetch them with"),
    "truncated zip": (_truncated(_whole_zip), "not a readable torch file"),
    "truncated legacy": (_truncated(_whole_legacy), "not a readable torch file"),
    "random bytes": (_random_bytes, "not a readable torch file"),
    "unknown network": (
        _unknown_network,
        r"the weights of no released network: found 0\.weight, 0\.bias; expected the tensors "
        r"of one of: PEGG-Net \(en_conv1\.conv\.0\.weight",
    ),
    "missing tensor": (
        _missing_tensor,
        r"not the weights of PEGG-Net \(pegg, 1 input channels\): expected 104 tensors, found "
        r"103; missing: de_conv2\.conv\.1\.running_var; unexpected: none",
    ),
}


@pytest.mark.parametrize("case", list(BAD_FILES))
def test_bad_file_is_one_line_naming_it_and_nothing_is_written(case, tmp_path, capsys):
    make, message = BAD_FILES[case]
    src = make(tmp_path / "src")
    out = tmp_path / "out" / "net.ckpt"
    with pytest.raises(ReleasedWeightsError, match=message):
        read_released(src)
    assert pegg_import([str(src), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"pegg: released weights error: {src}: ") and err.count("\n") == 1
    assert not (tmp_path / "out").exists()


def test_mismatched_architecture_lists_expected_and_found_tensors(tmp_path):
    path = save(original("pegg", 4).state_dict(), tmp_path / "pegg.pt")
    with pytest.raises(ReleasedWeightsError) as error:
        read_released(path, model="ggcnn")
    assert str(error.value) == (
        f"{path}: not the weights of GG-CNN (ggcnn): expected 20 tensors (conv1.weight, "
        "conv1.bias, conv2.weight, conv2.bias, conv3.weight, conv3.bias, ... (20 in all)), "
        "found 104 (en_conv1.conv.0.weight, en_conv1.conv.1.weight, en_conv1.conv.1.bias, "
        "en_conv1.conv.1.running_mean, en_conv1.conv.1.running_var, "
        "en_conv1.conv.1.num_batches_tracked, ... (104 in all))"
    )
    grconvnet = save(original("grconvnet", 4).state_dict(), tmp_path / "gr.pt")
    with pytest.raises(
        ReleasedWeightsError,
        match=r"not the weights of GG-CNN \(ggcnn, 4 input"
        r" channels\): expected 20 tensors, found 115; missing: convt1\.weight",
    ):
        read_released(grconvnet, model="ggcnn")


@pytest.mark.parametrize("module", ["payload_module", "models.peggnet"])
def test_class_outside_the_allow_list_is_refused_and_never_run(module, tmp_path, monkeypatch):
    marker = tmp_path / "ran"

    def write_marker(path):
        Path(path).write_text("the file's code ran")

    class Payload:
        def __reduce__(self):
            return write_marker, (str(marker),)

    write_marker.__module__, write_marker.__qualname__ = module, "write_marker"
    host = sys.modules.get(module) or types.ModuleType(module)
    monkeypatch.setitem(sys.modules, module, host)
    monkeypatch.setattr(host, "write_marker", write_marker, raising=False)
    path = save({"weight": torch.zeros(1), "payload": Payload()}, tmp_path / "evil.pt")

    with pytest.raises(ReleasedWeightsError) as error:
        read_released(path)
    assert str(error.value).startswith(
        f"{path}: refers to {module}.write_marker, which is not a class of the released networks"
    )
    assert not marker.exists()
    torch.load(path, weights_only=False)  # the payload is real: torch's own loader runs it
    assert marker.exists()


def test_missing_source_and_bad_options_exit_2_in_one_line(tmp_path, capsys):
    assert pegg_import([str(tmp_path / "nothing.pt"), "--out", str(tmp_path / "x.ckpt")]) == 2
    missing = tmp_path / "nothing.pt"
    assert capsys.readouterr().err == f"pegg: released weights error: {missing}: no such file\n"
    assert pegg_import([str(tmp_path / "a.pt"), "--out", "x.ckpt", "--modality", "depth"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pegg: configuration error: ")
    assert err.count("\n") == 1 and "--modality: invalid choice: 'depth'" in err
    assert list(tmp_path.iterdir()) == []
