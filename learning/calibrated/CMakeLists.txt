# The `calibrated` learner: an oracle with the true cameras (simulation only), the upper bound a
# perfectly calibrated stereo system reaches, for `calfree compare`.
calfree_add_plugin(calibrated SOURCES plugin.cpp LINK calfree::learning)
