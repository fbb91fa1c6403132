"""3D scene graphs of spark-dsg (the format Hydra writes) in and out of roomenv's :class:`Scene`.

Reading (:func:`read_scene_graph`), with spark-dsg's own loader (JSON, or its binary form):

* rooms: the ROOMS layer; objects: the OBJECTS layer; an object belongs to the room above it
  (its parent, or its parent's parent through places), else to the smallest room box holding its
  position, else to no room (counted in a warning);
* object names: the objects layer's labelspace (``metadata["labelspaces"]["_l2p0"]``) applied to
  ``semantic_label``, else the node's name; they become nyuClass and mpcat40 labels through
  :mod:`roomenv.name_mapping` (graphs roomenv wrote carry both labels in node metadata);
* room ground truth: the node's ``metadata["gt_labels"]`` list where present (several labels: any
  of them is a right answer; an empty list: unlabelled), else its labelspace name, else its name,
  each through :func:`roomenv.name_mapping.map_room_name` (unknown or outdoor names: unlabelled);
* a room's box: its bounding box, else the box of its objects' positions.

Writing (:func:`write_scene_graph`): a building node, rooms with boxes and labels, objects with
positions, boxes and labels, room-object and portal edges, labelspaces in the metadata.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np

from roomenv import labels
from roomenv.errors import MissingFileError, RoomenvError
from roomenv.name_mapping import NameMapper, map_room_name
from roomenv.scene.house_file import MAX_COORDINATE, MAX_ROOM_EXTENT
from roomenv.scene.model import Box, Level, Object, OrientedBox, Portal, Room, Scene

#: file suffixes of spark-dsg graphs (JSON, or spark-dsg's binary encoding)
GRAPH_SUFFIXES = (".json", ".sparkdsg", ".dsg")
ROOT_ID = 0


class SceneGraphError(RoomenvError, ValueError):
    """A scene-graph file that spark-dsg cannot read or that holds no rooms or objects."""


def is_scene_graph(path: str | Path) -> bool:
    """Whether ``path`` names a scene-graph file (rather than a habitat-layout scene)."""
    path = Path(path)
    return path.suffix.lower() in GRAPH_SUFFIXES and not path.is_dir()


def _spark_dsg():
    import spark_dsg

    return spark_dsg


def _metadata(attributes) -> dict:
    try:
        return json.loads(json.dumps(dict(attributes.metadata.get()), default=list))
    except (TypeError, ValueError):
        return {}


def _labelspace(graph, layer: str) -> dict[int, str]:
    dsg = _spark_dsg()
    try:
        return dict(graph.get_labelspace(graph.get_layer(getattr(dsg.DsgLayers, layer)).id, 0).labels_to_names)
    except Exception:   # noqa: BLE001  (spark-dsg raises bare RuntimeErrors for a missing labelspace)
        return {}


def _vector(values) -> np.ndarray:
    """A copy: spark-dsg hands out views of the graph's memory, freed with the graph."""
    return np.array(values, dtype=np.float64, copy=True)


def _node_name(node) -> str:
    name = node.id.str() if hasattr(node.id, "str") else str(node.id)
    return f"{name} ({node.attributes.name!r})" if node.attributes.name else name


def _coordinates(values, where: str, what: str, limit: float = MAX_COORDINATE) -> np.ndarray:
    """Three finite numbers within ``limit`` metres, else a SceneGraphError naming ``where`` (the
    file and node) and the field: a corrupt graph, not a building, and never silently used."""
    try:
        vector = _vector(values)
    except (TypeError, ValueError):
        vector = None
    if vector is None or vector.shape != (3,):
        raise SceneGraphError(f"{where}: {what} must be 3 numbers, got {values!r}")
    if not np.isfinite(vector).all() or np.abs(vector).max() > limit:
        raise SceneGraphError(f"{where}: {what} = {vector.tolist()} is implausible "
                              f"(each must be finite, |value| <= {limit:g} m)")
    return vector


def _metadata_field(metadata: dict, key: str, kind: type, where: str, nullable: bool = False):
    """``metadata[key]`` if it is there (None if not), a ``kind`` (a float may be written as a whole
    number; a JSON true or false is no number; null only where ``nullable``), else a SceneGraphError
    naming ``where`` and the key."""
    if key not in metadata or (nullable and metadata[key] is None):
        return None
    value = metadata[key]
    kinds = (int, float) if kind is float else (kind,)
    if isinstance(value, bool) or not isinstance(value, kinds):
        what = {float: "a number", int: "a whole number", str: "a string"}[kind]
        raise SceneGraphError(f"{where}: metadata {key!r} must be {what}, got {value!r}")
    return value


def _box(attributes, where: str) -> Box | None:
    box = attributes.bounding_box
    if not box.is_valid():   # spark-dsg's: no box, or a negative side
        return None
    center = _coordinates(box.world_P_center, where, "bounding_box.world_P_center")
    size = _coordinates(box.dimensions, where, "bounding_box.dimensions", MAX_ROOM_EXTENT)
    return Box(center - size / 2, center + size / 2)


#: spark-dsg's semantic labels are 32-bit; its NO_SEMANTIC_LABEL is the largest
MAX_SEMANTIC_LABEL = 2**32 - 1


def _check_semantic_labels(path: Path):
    """Every node's ``semantic_label`` in a JSON graph is a whole number spark-dsg can hold: a larger
    one would be read as another label (2**70 as 0), silently."""
    try:
        document = json.loads(path.read_bytes())
    except (ValueError, RecursionError):
        return   # spark-dsg names what is wrong with the file
    nodes = document.get("nodes") if isinstance(document, dict) else None
    for node in nodes if isinstance(nodes, list) else []:
        label = node.get("attributes", {}).get("semantic_label") if isinstance(node, dict) and isinstance(
            node.get("attributes"), dict) else None
        if label is not None and (isinstance(label, bool) or not isinstance(label, int)
                                  or not 0 <= label <= MAX_SEMANTIC_LABEL):
            raise SceneGraphError(f"{path}: node {node.get('id')}: semantic_label = {str(label)[:40]} is not a label "
                                  f"spark-dsg can hold (a whole number 0..{MAX_SEMANTIC_LABEL})")


def load_graph(path: str | Path):
    """A spark-dsg ``DynamicSceneGraph`` from a file; one-line errors for what spark-dsg refuses."""
    path = Path(path)
    if not path.is_file():
        raise MissingFileError(f"scene graph file not found: {path}")
    if path.suffix.lower() == ".json":
        _check_semantic_labels(path)
    try:
        return _spark_dsg().DynamicSceneGraph.load(str(path))
    except Exception as error:   # noqa: BLE001  (spark-dsg raises RuntimeError with parser messages)
        reason = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise SceneGraphError(f"{path}: spark-dsg cannot read this scene graph ({reason})") from None


def read_scene_graph(path: str | Path, embedding: bool = True, mappers: dict | None = None) -> Scene:
    """A :class:`Scene` (no mesh) from a spark-dsg graph file. ``mappers``: a
    :class:`~roomenv.name_mapping.NameMapper` per label space, to share reports across files."""
    dsg, path = _spark_dsg(), Path(path)
    graph = load_graph(path)
    mappers = mappers or {space: NameMapper(space, embedding) for space in labels.LABEL_SPACES}
    layers = {}
    for layer in ("ROOMS", "OBJECTS"):
        key = getattr(dsg.DsgLayers, layer)
        if not graph.has_layer(key) or graph.get_layer(key).num_nodes() == 0:
            raise SceneGraphError(f"{path}: the scene graph has no {layer} layer (or it has no nodes); "
                                  f"layers with nodes: {[l.id for l in graph.layers if l.num_nodes()]}")
        layers[layer] = graph.get_layer(key)
    notes: list[str] = []
    rooms, room_of_node = _read_rooms(graph, layers["ROOMS"], notes, path)
    objects = _read_objects(graph, layers, rooms, room_of_node, mappers, notes, path)
    for room in rooms:
        members = [o for o in objects if o.room_id == room.id]
        room.object_ids = [o.id for o in members]
        if room.box is None:
            points = np.array([o.position for o in members]).reshape(-1, 3)
            room.box = Box(points.min(0), points.max(0)) if len(points) else Box(room.position, room.position)
            room.height = float(room.box.size[2])
    empty = [r for r in rooms if not r.object_ids]
    if empty:
        notes.append(f"{len(empty)} room(s) have no objects: {', '.join(str(r.id) for r in empty[:8])}")
    portals = _read_portals(layers["ROOMS"], room_of_node)
    metadata = _metadata(graph)
    scene_id = metadata.get("scene") if isinstance(metadata.get("scene"), str) else path.name.split(".")[0]
    lo = np.min([r.box.lo for r in rooms], axis=0)
    hi = np.max([r.box.hi for r in rooms], axis=0)
    scene = Scene(scene_id, [Level(0, Box(lo, hi))], rooms, objects, portals, Box(lo, hi),
                  metadata={"source": "spark-dsg", "graph_file": str(path),
                            "object_names": {s: m.report.to_dict() for s, m in mappers.items()},
                            "graph_notes": notes})
    for note in notes:
        warnings.warn(f"{path}: {note}", stacklevel=2)
    return scene


def _room_labels(attributes, labelspace: dict[int, str], where: str) -> tuple[str, ...]:
    """The room's labels: gt_labels, else its labelspace name, else its name, each mapped."""
    metadata = _metadata(attributes)
    if "gt_labels" in metadata:
        names = metadata["gt_labels"] if isinstance(metadata["gt_labels"], list) else [metadata["gt_labels"]]
        if not all(isinstance(name, str) for name in names):
            raise SceneGraphError(f"{where}: metadata.gt_labels = {json.dumps(metadata['gt_labels'])[:80]} must be a "
                                  "room label or a list of room labels (strings)")
    elif attributes.semantic_label in labelspace:
        names = [labelspace[attributes.semantic_label]]
    else:
        names = [attributes.name]
    mapped = [map_room_name(str(n)) for n in names]
    return tuple(dict.fromkeys(m for m in mapped if m is not None))


def _read_rooms(graph, layer, notes, path) -> tuple[list[Room], dict[int, int]]:
    labelspace = _labelspace(graph, "ROOMS")
    rooms, room_of_node, used, unlabelled = [], {}, set(), []
    for node in sorted(layer.nodes, key=lambda n: n.id.value):
        attributes = node.attributes
        room_id = node.id.category_id if node.id.category_id not in used else max(used) + 1
        used.add(room_id)
        metadata, where = _metadata(attributes), f"{path}: room node {_node_name(node)}"
        room_labels = _room_labels(attributes, labelspace, where)
        label = room_labels[0] if room_labels else None
        if label is None:
            unlabelled.append(_node_name(node))
        box = _box(attributes, where)
        height = _metadata_field(metadata, "height", float, where)
        height = float(height) if height is not None else (float(box.size[2]) if box is not None else 0.0)
        if not 0 <= height <= MAX_ROOM_EXTENT:   # NaN fails this too
            raise SceneGraphError(f"{where}: height = {height} is implausible (0..{MAX_ROOM_EXTENT:g} m)")
        code = _metadata_field(metadata, "region_code", str, where) or labels.ROOM_LABEL_CODES.get(label, "-")
        level = _metadata_field(metadata, "level_id", int, where)
        rooms.append(Room(room_id, 0 if level is None else level,
                          code, label, box, _coordinates(attributes.position, where, "position"), height,
                          extra_labels=tuple(room_labels[1:])))
        room_of_node[node.id.value] = room_id
    if unlabelled:
        notes.append(f"{len(unlabelled)} room(s) have no room label (left out of the accuracy): "
                     f"{', '.join(unlabelled[:8])}")
    return rooms, room_of_node


def _room_above(graph, node, room_of_node: dict[int, int]) -> int | None:
    """The room a node hangs under: its parent, or a parent's parent (objects -> places -> rooms)."""
    frontier, seen = [node], set()
    for _ in range(8):
        parents = []
        for current in frontier:
            for parent in current.parents():
                if parent in room_of_node:
                    return room_of_node[parent]
                if parent not in seen and graph.has_node(parent):
                    seen.add(parent)
                    parents.append(graph.get_node(parent))
        if not parents:
            return None
        frontier = parents
    return None


def _read_objects(graph, layers, rooms, room_of_node, mappers, notes, path) -> list[Object]:
    labelspace = _labelspace(graph, "OBJECTS")
    boxes = sorted(((float(np.prod(np.maximum(r.box.size, 1e-6))), r) for r in rooms if r.box is not None),
                   key=lambda item: item[0])
    objects, outside_labelspace, by_box, homeless = [], 0, 0, []
    known_rooms = {r.id for r in rooms}
    vocabularies = {space: set(labels.vocabulary(space)) for space in ("nyuClass", "mpcat40")}
    for index, node in enumerate(sorted(layers["OBJECTS"].nodes, key=lambda n: n.id.value)):
        attributes, metadata = node.attributes, _metadata(node.attributes)
        where = f"{path}: object node {_node_name(node)}"
        position = _coordinates(attributes.position, where, "position")
        room_id = _metadata_field(metadata, "room_id", int, where)   # written by roomenv (-1: in no room)
        if room_id is not None and room_id != -1 and room_id not in known_rooms:
            raise SceneGraphError(f"{where}: metadata.room_id = {room_id} names no room of this graph (its rooms: "
                                  f"{', '.join(map(str, sorted(known_rooms)[:12]))})")
        if room_id is None:
            room_id = _room_above(graph, node, room_of_node)
            if room_id is None:
                room_id = next((r.id for _, r in boxes if r.box.contains(position)), None)
                by_box += room_id is not None
            if room_id is None:
                homeless.append(attributes.name or str(node.id))
                room_id = -1
        if labelspace and attributes.semantic_label in labelspace:
            name = labelspace[attributes.semantic_label]
        else:
            outside_labelspace += bool(labelspace) and attributes.semantic_label != attributes.NO_SEMANTIC_LABEL
            name = attributes.name
        if "nyuClass" in metadata and "mpcat40" in metadata:   # labels roomenv wrote
            nyu, mpcat = (_metadata_field(metadata, key, str, where, nullable=True)   # null: unmapped
                          for key in ("nyuClass", "mpcat40"))
            name = _metadata_field(metadata, "raw_category", str, where) or name
            nyu, mpcat = (None if label is None else labels.normalize_object_label(label, space)
                          for space, label in (("nyuClass", nyu), ("mpcat40", mpcat)))   # known misspellings
            for space, label in (("nyuClass", nyu), ("mpcat40", mpcat)):
                if label is not None and label not in vocabularies[space]:
                    raise SceneGraphError(f"{where}: metadata.{space} = {label!r} is not a {space} label")
        else:
            nyu, mpcat = mappers["nyuClass"](name), mappers["mpcat40"](name)
        category = _metadata_field(metadata, "category_index", int, where)
        objects.append(Object(index, room_id, -1 if category is None else category, str(name), nyu, mpcat,
                              _obb(attributes, metadata, position, where)))
    if outside_labelspace:
        notes.append(f"{outside_labelspace} object(s) have a semantic_label outside the objects labelspace; "
                     "their node names were used")
    if by_box:
        notes.append(f"{by_box} object(s) have no room edge and were placed by room box")
    if homeless:
        notes.append(f"{len(homeless)} object(s) are in no room (no room edge, no room box holds them): "
                     f"{', '.join(map(repr, homeless[:8]))}")
    return objects


def _obb(attributes, metadata, position, where: str) -> OrientedBox:
    stored = metadata.get("obb")
    if isinstance(stored, dict) and all(k in stored for k in ("center", "axis0", "axis1", "radii")):
        center, axis0, axis1, radii = (_coordinates(stored[k], where, f"metadata.obb.{k}")
                                       for k in ("center", "axis0", "axis1", "radii"))
        if (radii < 0).any():
            raise SceneGraphError(f"{where}: metadata.obb.radii = {radii.tolist()} has a negative radius")
        return OrientedBox(center, axis0, axis1, radii)
    box = _box(attributes, where)
    if box is None:
        return OrientedBox(position, [1, 0, 0], [0, 1, 0], np.zeros(3))
    return OrientedBox(box.center, [1, 0, 0], [0, 1, 0], box.size / 2)


def _read_portals(layer, room_of_node) -> list[Portal]:
    portals = []
    for edge in layer.edges:
        if edge.source in room_of_node and edge.target in room_of_node:
            a, b = room_of_node[edge.source], room_of_node[edge.target]
            portals.append(Portal(len(portals), a, b, "door", Box(np.zeros(3), np.zeros(3))))
    return portals


# ---------------------------------------------------------------------- writing
def scene_to_graph(scene: Scene):
    """A spark-dsg graph of a scene: building B0, rooms R<id>, objects O<id>; labelspaces: nyuClass
    for objects, the room labels for rooms; each object's nyuClass and mpcat40 labels, raw category
    and oriented box in its node metadata, so reading it back loses nothing."""
    dsg = _spark_dsg()
    graph = dsg.DynamicSceneGraph()
    nyu = labels.nyu_vocabulary()
    nyu_index = {name: i for i, name in enumerate(nyu)}
    box = scene.box or Box(np.min([r.box.lo for r in scene.rooms], 0), np.max([r.box.hi for r in scene.rooms], 0))
    building = dsg.SemanticNodeAttributes()
    building.name = scene.id
    building.position = box.center
    graph.add_node(dsg.DsgLayers.BUILDINGS, dsg.NodeSymbol("B", ROOT_ID), building)
    for room in scene.rooms:
        attributes = dsg.RoomNodeAttributes()
        attributes.name = room.label or labels.REGION_CODES.get(room.region_code, ("", None))[0]
        attributes.semantic_label = labels.ROOM_LABELS.index(room.label) if room.label else attributes.NO_SEMANTIC_LABEL
        attributes.position = room.box.center
        attributes.bounding_box = dsg.BoundingBox(room.box.size, room.box.center)
        attributes.metadata.set({"gt_labels": list(room.labels), "region_code": room.region_code,
                                 "level_id": int(room.level_id), "height": float(room.height)})
        graph.add_node(dsg.DsgLayers.ROOMS, dsg.NodeSymbol("R", room.id), attributes)
        graph.insert_edge(dsg.NodeSymbol("B", ROOT_ID), dsg.NodeSymbol("R", room.id))
    room_ids = {r.id for r in scene.rooms}
    for obj in scene.objects:
        attributes = dsg.ObjectNodeAttributes()
        attributes.name = obj.raw_category
        attributes.semantic_label = nyu_index.get(obj.nyu_class, attributes.NO_SEMANTIC_LABEL)
        attributes.position = obj.position
        aabb = obj.obb.aabb()
        attributes.bounding_box = dsg.BoundingBox(aabb.size, aabb.center)
        attributes.metadata.set({
            "nyuClass": obj.nyu_class, "mpcat40": obj.mpcat40, "raw_category": obj.raw_category,
            "category_index": int(obj.category_index), "room_id": int(obj.room_id) if obj.room_id in room_ids else -1,
            "obb": {k: getattr(obj.obb, k).tolist() for k in ("center", "axis0", "axis1", "radii")}})
        graph.add_node(dsg.DsgLayers.OBJECTS, dsg.NodeSymbol("O", obj.id), attributes)
        if obj.room_id in room_ids:
            graph.insert_edge(dsg.NodeSymbol("R", obj.room_id), dsg.NodeSymbol("O", obj.id))
    for portal in scene.portals:
        if portal.room0 in room_ids and portal.room1 in room_ids and portal.room0 != portal.room1:
            graph.insert_edge(dsg.NodeSymbol("R", portal.room0), dsg.NodeSymbol("R", portal.room1))
    graph.set_labelspace(dsg.Labelspace(dict(enumerate(nyu))), graph.get_layer(dsg.DsgLayers.OBJECTS).id, 0)
    graph.set_labelspace(dsg.Labelspace(dict(enumerate(labels.ROOM_LABELS))), graph.get_layer(dsg.DsgLayers.ROOMS).id, 0)
    graph.metadata.add({"scene": scene.id, "source": f"roomenv ({scene.metadata.get('source', 'scene')})",
                        "object_labelspace": "nyuClass"})
    return graph


def write_scene_graph(scene: Scene, path: str | Path) -> Path:
    """Write ``scene`` as a spark-dsg graph (JSON for ``.json``, spark-dsg's binary otherwise)."""
    path = Path(path)
    if path.suffix.lower() not in GRAPH_SUFFIXES:
        raise SceneGraphError(f"{path}: a scene graph file ends in one of {list(GRAPH_SUFFIXES)}")
    scene_to_graph(scene).save(str(path), include_mesh=False)
    # spark-dsg does not report a failed write (a full disk): the file must be there, whole
    if not path.is_file() or path.stat().st_size == 0:
        raise SceneGraphError(f"{path}: the scene graph could not be written (no file, or an empty one: is the disk "
                              "full?)")
    load_graph(path)
    return path
