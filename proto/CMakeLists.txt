# Filled in by the proto layer.
