"""A ROS 2 `.msg` schema as bags and the Foxglove protocol carry it (the main
type, then each nested type after a line of 80 `=` and `MSG: name`), registered
as `rosbags` types so that `typestore.deserialize_cdr` decodes its messages.
Shared by check_mcap.py and foxglove_client.py."""
from rosbags.typesys import get_types_from_msg


class SchemaError(Exception):
    pass


def register_schema(typestore, name, text):
    """Registers `text` (the schema of type `name`) and its nested types in `typestore`."""
    parts = text.split("=" * 80 + "\n")
    types = dict(get_types_from_msg(parts[0], name))
    for part in parts[1:]:
        header, _, body = part.partition("\n")
        if not header.startswith("MSG: "):
            raise SchemaError(f"schema {name}: a nested part starts {header!r}")
        nested = header[5:]
        if "/msg/" not in nested:
            pkg, _, msg = nested.partition("/")
            nested = f"{pkg}/msg/{msg}"
        types.update(get_types_from_msg(body, nested))
    typestore.register(types)
