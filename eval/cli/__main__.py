"""`python -m eval.cli`: the `mol-env` entry point."""

from eval.cli import main

main()
