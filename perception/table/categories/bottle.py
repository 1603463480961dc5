"""Bottle: may lie on its side; standing, it must show about the height the network gives."""

from perception.table.categories import TableRules, shows_its_height

RULES = TableRules("bottle", lies=True, stands=shows_its_height)
