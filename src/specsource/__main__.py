"""``python -m specsource``: the command line (:func:`specsource.cli.main.main`)."""

from __future__ import annotations

from specsource.cli.main import main

if __name__ == "__main__":
    main()
