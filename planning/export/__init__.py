"""Plan exports, one writer per format, each in its own module (import from the module):

- ``planning.export.krl``         KUKA KRL programs (``.src`` + ``.dat``)
- ``planning.export.trajectory``  joint-trajectory samples as CSV and JSON
- ``planning.export.glb``         part meshes with per-face colours as GLB
- ``planning.export.viewpoints``  the selected viewpoints as CSV

Service code only stores what these return as job artifacts.
"""
