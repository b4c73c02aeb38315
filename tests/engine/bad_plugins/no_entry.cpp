// A shared library that is not a calfree plugin: it exports no manifest.
extern "C" int calfree_not_a_plugin() { return 42; }
