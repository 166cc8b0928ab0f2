"""Roughing from stock, setup by setup: Z-level regions of the stock that remains (levels),
cleared with constant-engagement paths (adaptive), and the stock carried from one setup to the
next (roughing)."""
