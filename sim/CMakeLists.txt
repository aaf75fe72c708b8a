# Filled in by the sim layer.
