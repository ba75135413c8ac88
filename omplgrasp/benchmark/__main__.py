"""``python -m omplgrasp.benchmark --unit JSON``: one unit, in this process (internal)."""

from .unit import main

main()
