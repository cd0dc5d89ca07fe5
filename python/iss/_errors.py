"""The package's exceptions."""


class SceneError(ValueError):
    """A scene that cannot be used: ``file`` names where it came from, ``json_path`` the field
    (``strands[2].length``, ``crossings[0].order``; ``$`` for the document), ``reason`` why.

    ``str(error)`` is ``"FILE: JSON.PATH: reason"``, as the CLI prints it.
    """

    def __init__(self, file: str, json_path: str, reason: str):
        super().__init__(f"{file}: {json_path}: {reason}")
        self.file = file
        self.json_path = json_path
        self.reason = reason

    def __reduce__(self):  # picklable across processes
        return (SceneError, (self.file, self.json_path, self.reason))
