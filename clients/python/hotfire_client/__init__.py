"""hotfire_client: the Python client of hotfired (proto/hotfire/v1/session_service.proto).

Client (connection, token, TLS) -> Session (a context manager that closes the run) ->
Streamer (numpy arrays in, resumed by itself after a broken stream) -> StreamResult (RunOutputs
as numpy arrays or a pandas DataFrame with outputs.csv's columns, AlarmEvent and Episode
dataclasses). Errors are HotfireError(code, message). See clients/python/README.md.
"""

from .client import Client, DetectorInfo, RunSummary, Session, TlsOptions, Watch
from .decimated import DecimatedSeries
from .errors import HotfireError
from .events import AlarmEvent, Episode, episodes_from_events
from .files import load_config, read_recording
from .kept_run import AlarmLedger, KeptRun, RunMove
from .outputs import DetectorOutputs, OutputsCollector, RunOutputs
from .streamer import StreamResult, StreamStats, Streamer
from ._version import __version__  # after the stubs' import, whose error says what to install

__all__ = ["AlarmEvent", "AlarmLedger", "Client", "KeptRun", "RunMove", "DecimatedSeries", "DetectorInfo", "DetectorOutputs", "Episode", "HotfireError",
           "OutputsCollector", "RunOutputs", "RunSummary", "Session", "StreamResult", "StreamStats",
           "Streamer", "TlsOptions", "Watch", "__version__", "episodes_from_events", "load_config",
           "read_recording"]
