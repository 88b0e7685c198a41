"""`python -m robolang`: the `robolang` command, for when its script is not on PATH."""

import sys

from runtime.cli.main import main

sys.exit(main())
