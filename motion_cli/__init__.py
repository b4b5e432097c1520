"""The project's command lines that drive Blender: the batch, the demo and their renders.

The top layer: it may import ``sample_rigs``, ``blender_addon`` and ``motion_core``;
nothing imports it. It is not part of the installable add-on (it needs the ``bpy``
module as a Python package, or ``blender -b -P``).
"""
