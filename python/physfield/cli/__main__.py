"""``python -m physfield.cli``."""

from physfield.cli import main

main()
