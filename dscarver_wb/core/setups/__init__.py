"""Stage 3, setups and patches (the paper's section 4): the fewest fixture setups and their
machinable patches.

In: an `Accessibility` result. Out: `decomposition.Decomposition`: setups (the part's up direction,
fixture frame) and patches (cells, tool axis, A/C of a table-tilting machine), proven minimal.

    kinematics     setup frames, A/C positions, the program frame of a patch
    setcover       Chvatal's greedy and proven-minimum set covers (HiGHS)
    graphcut       alpha-expansion over the cell graph (PyMaxflow)
    heightfield    height-field regions with the cutter's girth
    decomposition  covers, label propagation, graph-cut boundaries, patches per setup
"""
