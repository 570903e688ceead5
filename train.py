"""Train a grasp network: ``python train.py model=pegg data=jacquard data.root=...``.

A thin wrapper: the logic lives in ``pegg.training``; configs are in ``conf/``.
"""

from pegg.cli.train import main

if __name__ == "__main__":
    main()
