"""`python3 -m shoal_post SUBCOMMAND ...` (with python/ on PYTHONPATH): the same as python/shoal-post."""
import sys

from .cli import main

sys.exit(main())
