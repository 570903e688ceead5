"""``pegg-prepare`` / ``python -m pegg.cli.prepare``: prepare a dataset once for fast loading
(:mod:`pegg.data.prepared`), from the Hydra configs in ``conf/`` (``prepare.yaml``).

Examples::

    pegg-prepare data=jacquard data.root=/data/jacquard               # 224 px, RGB-D
    pegg-prepare data=cornell data.root=/data/cornell data.input_size=480 data.num_workers=8
    pegg-prepare data=synthetic modality=d                             # generated first if missing

A prepared folder that already matches the raw files is kept; one that does not is rebuilt, and
the log says what differed. ``verify=true`` compares every source file's content hash too, not
only its size and modification time (slower: it reads every file).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from pegg.cli.config_help import show_config_help
from pegg.errors import UserError, one_line_errors

if TYPE_CHECKING:
    from omegaconf import DictConfig


def run(cfg: DictConfig) -> Path:
    """Build (or keep) the prepared form of ``cfg.data``; prints and returns its folder."""
    from hydra.errors import InstantiationException
    from hydra.utils import instantiate

    from pegg.data.datamodules import SyntheticDataModule

    try:
        verify = bool(cfg.get("verify")) or bool(cfg.data.get("prepared_verify"))
        datamodule = instantiate(cfg.data, prepared=True, prepared_verify=verify, _convert_="all")
    except InstantiationException as error:
        if isinstance(error.__cause__, UserError):  # a bad data folder: its one line
            raise error.__cause__ from None
        raise
    datamodule.prepare_data()
    module = datamodule.module if isinstance(datamodule, SyntheticDataModule) else datamodule
    location = module.prepared_location
    print(f"pegg-prepare: {location}")
    return location


def main() -> None:
    """The console entry point (``--debug`` keeps tracebacks; see README "Troubleshooting");
    ``--help`` alone is answered without Hydra (:mod:`pegg.cli.config_help`)."""
    if show_config_help("pegg-prepare", "prepare", __doc__):
        return
    import hydra

    from pegg.cli.common import CONFIG_DIR, check_command_line, take_debug_flag
    from pegg.training.config_checks import check_prepare_values

    take_debug_flag()
    check_command_line("prepare", check_prepare_values)
    task = one_line_errors(run)
    hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="prepare")(task)()


if __name__ == "__main__":
    main()
