"""The bottom layer: what every other package needs and that knows nothing of geometry or rendering.

Errors (``errors``), atomic writes, links and checksums (``files``), the sequence lock
(``locking``), safe file names (``names``), PNG images (``images``), the typed Parquet tables
(``tables``), seeded random streams (``seeding``), JSON text (``jsontext``), the render journal
and its replay (``journal``), the task map that runs work here or on a Dask cluster (``tasks``),
progress counting (``progress``) and the installed version (``version``). It imports no other
package of the project.
"""
