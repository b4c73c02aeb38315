# engine/: config, plugin loader, sessions, and the calfree program.
