"""The result of an experiment or benchmark: printed as JSON, and saved when a path is given."""

import json


def emit_json(result, path=None):
    """Print ``result`` as indented JSON; also write it to ``path`` if one is given."""
    print(json.dumps(result, indent=2))
    if path:
        with open(path, 'w', encoding='utf-8') as stream:
            json.dump(result, stream, indent=2)
