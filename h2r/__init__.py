"""The project's one import name: `h2r.datasets`, `h2r.translation`, `h2r.render`, ... are the folders at the top of
the checkout (datasets/, translation/, render/, ...), which keep the layout a reader sees. Installed under `h2r`
alone, the project puts no `datasets`, `robot`, `evaluate` or any other common name on the environment's import
path, so Hugging Face's `datasets` (which LeRobot's reader needs) and every other library keep their names.

The commands run from the checkout as before (`python -m render ...`, `python train.py ...`) or from anywhere as
`python -m h2r.render ...`.
"""

from pathlib import Path

# This package's modules are the checkout's top-level folders and modules.
__path__ = [str(Path(__file__).resolve().parent.parent)]
