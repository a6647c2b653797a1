"""``handgrasp bench``: the native solver timed side by side with its peers. See ``docs/bench.md``."""
