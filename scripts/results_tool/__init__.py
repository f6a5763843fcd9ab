"""``scripts/results.sh``: every result the pages quote, written and rendered by one command."""
