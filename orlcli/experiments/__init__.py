"""One engine per command: a frozen config in, a named result out; pure computation."""
