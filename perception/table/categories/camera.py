"""Camera: a box, whose yaw, in-plane centre and footprint extents come from the rectangle of
its points on the table; standing, it shows about the height the network gives."""

from perception.table.categories import TableRules, shows_its_height, snap_box

RULES = TableRules("camera", stands=shows_its_height, snap=snap_box)
