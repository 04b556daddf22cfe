"""One engine per command: a frozen config in, a named result out; pure computation.

Beside the engines, what they share: the paper's published numbers (``published``) and
the sentences that read their statistics aloud (``verdicts``).
"""
