# learning/: the database (memory table in the SDK, SQLite store here), SPSA, and the learner
# strategies, each a plugin.
