"""Evaluate a checkpoint: ``python eval.py ckpt_path=... data=cornell data.root=...``.

A thin wrapper: the logic lives in ``pegg.evaluation``; configs are in ``conf/``.
"""

from pegg.cli.eval import main

if __name__ == "__main__":
    main()
