"""MCAP input and output: typed channels (schemas/msg, CDR), atomic files, provenance metadata."""

from durumi_fdi.mcapio.atomic import atomic_write, atomic_write_text
from durumi_fdi.mcapio.provenance import file_digest, is_up_to_date
from durumi_fdi.mcapio.read import read_flight
from durumi_fdi.mcapio.write import write_flight

__all__ = ["atomic_write", "atomic_write_text", "file_digest", "is_up_to_date", "read_flight", "write_flight"]
