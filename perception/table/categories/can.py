"""Can: may lie on its side; standing, it shows its height and its side is a cylinder, whose
circle gives its centre on the table."""

from perception.table.categories import TableRules, shows_its_height
from perception.table.fits import centre_on_cylinder


def snap_to_cylinder(R, t, size, points, plane, box, estimate, config):
    """The centre from a circle of the estimated radius fitted to the side between 20 and 80 %
    of the height (a bottle's shoulders and a bowl's open top do not fit one)."""
    centred = centre_on_cylinder(R, t, size, points, plane, box.top)
    return (R, t, size, "upright") if centred is None else (R, centred, size, "upright+circle")


RULES = TableRules("can", lies=True, stands=shows_its_height, snap=snap_to_cylinder)
