# Filled in by the rcss layer.
