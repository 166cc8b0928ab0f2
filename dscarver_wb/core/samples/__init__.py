"""Built-in sample parts (out of the pipeline): freeform solids and surfaces the demo and the
offline tests make themselves, so nothing depends on files from outside.

    models   blob, ring, relief, slotted block, tee, plates, caps, spheres, cylinders, tori
"""
