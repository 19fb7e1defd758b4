"""Prints the performance figures: the same as `drake-imitation bench`."""

import sys

from drake_imitation.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", *sys.argv[1:]]))
