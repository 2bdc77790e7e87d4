"""Typed errors the Blender layer turns into user-facing reports."""


class ColorizerError(Exception):
    """Base of every error meant to be shown to the user as is."""


class PaletteError(ColorizerError):
    """A region, colour or theme that no palette can be made of."""


class TextureLibraryError(ColorizerError):
    """The texture library is missing, corrupt or has nothing to offer."""
