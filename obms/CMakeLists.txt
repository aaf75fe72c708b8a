# Filled in by the obms layer.
