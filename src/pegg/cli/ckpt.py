"""``pegg-ckpt``: look after checkpoint files.

    pegg-ckpt upgrade FILE [FILE ...]   # write the network card into files written without one
    pegg-ckpt show FILE                 # print a checkpoint's network card (JSON)

``upgrade`` makes the card of a checkpoint that carries none from its run folder
(``<run>/.hydra/config.yaml``: depth and hole rule;
:func:`pegg.training.checkpoint.checkpoint_card`) and writes it into the file in place,
atomically (:mod:`pegg.atomic`: the old file stays whole until the new one is complete);
weights and everything else are kept. A file that carries a card is left as it is.
"""

from __future__ import annotations

import json
import sys

from pegg.cli.arguments import CommandParser
from pegg.errors import one_line_errors

PROG = "pegg-ckpt"


def build_parser() -> CommandParser:
    parser = CommandParser(prog=PROG, description="Look after pegg checkpoint files.")
    commands = parser.add_subparsers(
        dest="command", required=True, metavar="COMMAND", parser_class=CommandParser
    )
    upgrade = commands.add_parser(
        "upgrade",
        help="write the network card (from the run folder) into checkpoints without one",
    )
    upgrade.add_argument("files", nargs="+", metavar="FILE", help="checkpoint files")
    show = commands.add_parser("show", help="print a checkpoint's network card as JSON")
    show.add_argument("file", metavar="FILE", help="a checkpoint file or pretrained:<name>")
    return parser


@one_line_errors
def main(argv: list[str] | None = None) -> int:
    """Run ``pegg-ckpt``; a bad file or argument is one ``pegg: <kind>:`` line, status 2."""
    args = build_parser().parse_args(argv)
    from pegg.training.checkpoint import read_card, upgrade_checkpoint  # loads Lightning

    if args.command == "show":
        print(json.dumps(read_card(args.file, "FILE").to_json(), indent=2))
        return 0
    for file in args.files:
        card, changed = upgrade_checkpoint(file)
        what = "wrote its card" if changed else "already carries its card"
        print(f"{PROG}: {file}: {what} (depth {card.depth}, holes {card.holes})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
