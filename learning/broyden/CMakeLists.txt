# The `broyden` learner: uncalibrated visual servoing (learning/broyden.cpp), a peer of the
# paper's SPSA for `calfree compare`.
calfree_add_plugin(broyden SOURCES plugin.cpp LINK calfree::learning)
