"""`python -m tigerbug.cli ...` is the `tigerbug` command."""
import sys

from .main import main

sys.exit(main())
