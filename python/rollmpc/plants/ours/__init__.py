"""Our plant: the vehicle model (`plant`), its parameters (`params`) and its Magic Formula tyre (`tyre`)."""
