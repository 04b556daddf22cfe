"""The sentences that read a run's statistics aloud: verdicts of tests and comparisons.

Pure text from numbers (no files, no terminal): engines quote these sentences in
their ``results()`` and the console prints them. Each command's verdicts have a
section of their own below.
"""

from __future__ import annotations
