"""Many logs: discover them, run the stage graph on each on a local process pool or a Dask cluster, journal.

See ``docs/batch.md``. Dask is imported only when a scheduler is given (extra ``durumi-fdi[dask]``).
"""

from durumi_fdi.batch.discover import Discovery, FoundLog, discover
from durumi_fdi.batch.journal import read_journal
from durumi_fdi.batch.runner import run_batch
from durumi_fdi.batch.task import Task, run_task

__all__ = ["Discovery", "FoundLog", "Task", "discover", "read_journal", "run_batch", "run_task"]
