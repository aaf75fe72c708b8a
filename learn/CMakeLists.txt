# Filled in by the learn layer.
