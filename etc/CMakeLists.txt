# Filled in by the etc layer.
