"""``python -m wristdrake COMMAND``: the ``wristdrake`` command line."""

import sys

from wristdrake.apps.cli import main

if __name__ == "__main__":
    sys.exit(main())
