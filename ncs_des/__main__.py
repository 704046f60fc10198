"""``python -m ncs_des``: the ``ncs-des`` command line."""

import sys

from .cli.main import main

sys.exit(main())
