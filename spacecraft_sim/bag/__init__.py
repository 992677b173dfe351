"""rosbag2-compatible MCAP bags: the writer, crash recovery, message definitions, errors.

A facade over ``errors`` (the leaf), ``msgdefs``, ``metadata`` (the layout writer and recovery
share), ``writer`` and ``recover``: ``from spacecraft_sim.bag import BagWriter, recover, BagError``.
"""
from spacecraft_sim.bag.errors import BagError
from spacecraft_sim.bag.metadata import qos_profile
from spacecraft_sim.bag.msgdefs import message_definition, type_description_hash
from spacecraft_sim.bag.recover import RecoverySummary, recover, recover_main
from spacecraft_sim.bag.writer import BagWriter

__all__ = ['BagError', 'BagWriter', 'RecoverySummary', 'message_definition', 'qos_profile',
           'recover', 'recover_main', 'type_description_hash']
