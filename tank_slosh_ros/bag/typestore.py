"""The rosbags type store by name, extended with ``.msg`` definitions from a folder."""

from __future__ import annotations

import functools
from pathlib import Path
from typing import TYPE_CHECKING

from tank_slosh_ros.errors import TankSloshError

if TYPE_CHECKING:
    from rosbags.typesys.store import Typestore

__all__ = ['DEFAULT_TYPESTORE', 'TYPESTORES', 'BagError', 'load_typestore', 'shared_typestore']

DEFAULT_TYPESTORE = 'ros2_jazzy'
TYPESTORES = ('ros2_jazzy', 'ros2_humble', 'ros2_iron', 'ros2_foxy', 'ros2_galactic',
              'ros2_kilted', 'ros1_noetic')
"""Names for ``--typestore``: rosbags' ``Stores`` members (never ``LATEST``, which moves)."""


class BagError(TankSloshError):
    """A bag cannot be read, has the wrong topics or types, or cannot be written."""


def load_typestore(name: str = DEFAULT_TYPESTORE, *, msg_dir: str | Path | None = None
                   ) -> Typestore:
    """A rosbags type store, with extra message types from ``.msg`` files.

    Args:
        name: One of ``TYPESTORES``.
        msg_dir: Folder laid out as ``<package>/msg/<Name>.msg`` (as in a ROS workspace);
            each file registers ``<package>/msg/<Name>``.

    Raises:
        BagError: For an unknown store name, a missing folder or an unparsable definition.
    """
    from rosbags.typesys import Stores, TypesysError, get_types_from_msg, get_typestore

    if name not in TYPESTORES:
        raise BagError(f'unknown typestore {name!r} (known: {", ".join(TYPESTORES)})')
    store = get_typestore(Stores[name.upper()])
    if msg_dir is None:
        return store
    folder = Path(msg_dir)
    if not folder.is_dir():
        raise BagError(f'--msg-dir {folder}: not a folder')
    types = {}
    for path in sorted(folder.glob('*/msg/*.msg')):
        typename = f'{path.parent.parent.name}/msg/{path.stem}'
        try:
            types.update(get_types_from_msg(path.read_text(encoding='utf-8'), typename))
        except (TypesysError, UnicodeDecodeError) as exc:
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise BagError(f'{path}: cannot parse message definition ({first})') from None
    if not types:
        raise BagError(f'--msg-dir {folder}: no <package>/msg/<Name>.msg files')
    try:
        store.register(types)
    except TypesysError as exc:
        raise BagError(f'--msg-dir {folder}: {exc}') from None
    return store


@functools.lru_cache(maxsize=len(TYPESTORES))
def shared_typestore(name: str = DEFAULT_TYPESTORE) -> Typestore:
    """``load_typestore(name)`` made once per process, to be read and never registered into.

    Building a store costs about 10 ms, and a store keeps the (de)serialisers it has compiled,
    so the replays of a fleet share one per name.

    Raises:
        BagError: For an unknown store name.
    """
    return load_typestore(name)


Definition = tuple[str, str, str, str]
"""A connection's ``(msgtype, definition format name, definition text, digest)``."""


@functools.lru_cache(maxsize=16)
def bag_typestore(definitions: tuple[Definition, ...], msgtypes: frozenset[str], *,
                  ros2: bool, default: Typestore | None) -> Typestore:
    """The types of a bag whose connections carry ``definitions``, made once per process.

    What ``rosbags.highlevel.AnyReader`` builds on every open (``AnyReader._open``, rosbags
    0.11.9): every ``MSG`` or ``IDL`` definition parsed and registered in a new store, later
    connections' types over earlier ones, each type's digest checked (RIHS01 for ROS 2, the
    MD5 sum for ROS 1); ``default``'s types when no connection has a definition.  Then the
    ``default`` types the bag lacks are added when one of ``msgtypes`` is not defined (an old
    sqlite3 bag without definitions, a ROS 1 bag's custom type).  The drives of a fleet
    carry the same definitions: their reading shares one store, with the (de)serialisers it
    has compiled (~10 ms an open and ~9 ms a type's first deserialisation on a new store).
    Nothing may register into the store returned.

    Args:
        definitions: Of every connection with a definition, in the bag's order.
        msgtypes: The types of all connections.
        ros2: Whether the bag is ROS 2 (digests are RIHS01 hashes, else MD5 sums).
        default: The store for what the bag does not define.

    Raises:
        rosbags.highlevel.AnyReaderError: A digest that does not match its definition, or
            no definitions and no ``default``.
        rosbags.typesys.TypesysError: A definition that does not parse.
    """
    from rosbags.highlevel import AnyReaderError
    from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore

    types: dict = {}
    digests: dict[str, str] = {}
    sep = '=' * 80 + '\n'
    for msgtype, fmt, text, digest in definitions:
        if fmt == 'MSG':
            types.update(get_types_from_msg(text, msgtype))
        elif text.startswith(f'{sep}IDL: '):   # several IDL files, each under a header line
            for part in text.split(sep)[1:]:
                types.update(get_types_from_idl(part.split('\n', 1)[1]))
        else:
            types.update(get_types_from_idl(text))
        if digest:
            digests[msgtype] = digest
    if not definitions and msgtypes:
        if default is None:
            raise AnyReaderError('Bag contains no type definitions. Instantiate AnyReader '
                                 'with a default_typestore argument.')
        types.update(default.fielddefs)
    store = get_typestore(Stores.EMPTY)
    store.register(types)
    for msgtype, digest in digests.items():
        have = store.hash_rihs01(msgtype) if ros2 else store.generate_msgdef(msgtype)[1]
        if have != digest:
            raise AnyReaderError(f'Message type {msgtype!r} hash mismatch {have} != {digest}')
    if default is not None and not msgtypes <= set(store.fielddefs):
        extra = {k: v for k, v in default.fielddefs.items() if k not in store.fielddefs}
        if extra:
            store.register(extra)
    return store
