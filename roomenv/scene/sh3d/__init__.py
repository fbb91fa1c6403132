"""Sweet Home 3D homes (``.sh3d`` zips or ``Home.xml`` files) imported into the habitat layout.

Geometry: Sweet Home 3D's units are centimetres with the plan's y pointing down; here x stays,
y flips (world y = -plan y) and z is up, in metres. Levels give elevations and heights; walls are
extruded with their thickness and height (round walls in 8 straight pieces), each side in its own
colour, with openings cut where doors and windows stand, and their baseboards along the sides that
have one (cut at doors); room polygons give floors, ceilings and region boxes; each piece of
furniture is its OBJ model (from the home's zip, a folder or a jar) turned by ``modelRotation``,
mirrored by ``modelMirrored``, scaled to ``width`` x ``depth`` x ``height``, turned by ``angle``
and set at ``x``, ``y``, ``elevation``, coloured by its ``color``, its ``<material>`` colours or the
model's own materials (its MTL files, and for names they do not define Java3D's default OBJ
materials - "white", "flblonde", "silver", ... - which most of the furniture catalog's models name
without any MTL; Sweet Home 3D's OBJ loader carries them, and they are read from Debian's jar).
Textures: a room's ``floorTexture``/``ceilingTexture`` and a wall's ``leftSideTexture``/
``rightSideTexture`` are mapped images, tiled every ``width`` x ``height`` cm (times ``scale``),
turned by ``angle`` and shifted by ``xOffset``/``yOffset`` as Sweet Home 3D does: floors and
ceilings in plan coordinates, walls along the wall from its start and up from its foot. A model
material's ``map_Kd`` image is mapped with the model's own texture coordinates (a part without
them, and a baseboard's texture, is drawn in the image's mean colour, as the built-in houses'
decimated furniture is). A texture set on a piece itself covers its model but its window panes,
laid as Sweet Home 3D lays it: across the piece's width and up its front, running on over its top,
in tiles of the texture's cm; a ``<material>``'s texture maps the model's own texture coordinates
(turned by its angle) where the part has them, and is laid the same way where it has not. Each
image becomes one textured part of the scene mesh (furniture faces keep their object's id), which
the renderer draws like a generated house's architecture. A colour attribute wins over a texture.
Each piece is one object, in the room whose polygon holds it on its level.

Names: rooms through :func:`roomenv.name_mapping.map_room_name`, objects through
:func:`roomenv.name_mapping.map_object_names`; unnamed rooms, outdoor spaces and names that map to no
room label stay unlabelled (out of the accuracy). :func:`import_home` returns a summary of what was
kept and dropped, with reasons.


Modules: :mod:`.archive` (Home.xml, the zip, folder or jar it comes from, levels and pieces),
:mod:`.materials` (colours and textures), :mod:`.models` (furniture OBJ models), :mod:`.walls` (walls,
openings, baseboards, floors) and :mod:`.home` (the import itself).
"""

from roomenv.scene.sh3d.archive import (EXAMPLES, JAR_NAME, MAX_GROUP_DEPTH, OBJ_LOADER_CLASS, HomeFormatError, Resources,
                                       class_strings, debian_jar, default_materials, example_homes)
from roomenv.scene.sh3d.home import ImportedHome, import_examples, import_home, summary_lines

__all__ = ["EXAMPLES", "JAR_NAME", "MAX_GROUP_DEPTH", "OBJ_LOADER_CLASS", "HomeFormatError", "ImportedHome", "Resources",
           "class_strings", "debian_jar", "default_materials", "example_homes", "import_examples", "import_home",
           "summary_lines"]
