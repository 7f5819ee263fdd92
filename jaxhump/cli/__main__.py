"""`python -m jaxhump.cli`: the `jaxhump` command."""

import sys

from . import main

sys.exit(main())
