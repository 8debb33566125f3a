"""Entry point of ``python -m bench.docker`` (see check.py)."""

import sys

from bench.docker.check import main

sys.exit(main())
