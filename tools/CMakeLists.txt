# Filled in by the tools layer.
