"""plotly.js, served from the installed plotly package: one file, never a CDN."""

from pathlib import Path

import plotly
from django.contrib.staticfiles.finders import BaseFinder
from django.core.files.storage import FileSystemStorage

PLOTLY_FILE = Path(plotly.__file__).parent / "package_data" / "plotly.min.js"
PLOTLY_PATH = "vendor/plotly.min.js"


class PlotlyFinder(BaseFinder):
    """Finds ``vendor/plotly.min.js`` in the plotly package, and nothing else there."""

    def check(self, **kwargs):
        return []

    def find(self, path, find_all=False, **kwargs):
        if path != PLOTLY_PATH:
            return []
        return [str(PLOTLY_FILE)] if find_all else str(PLOTLY_FILE)

    def list(self, ignore_patterns):
        storage = FileSystemStorage(location=PLOTLY_FILE.parent)
        storage.prefix = "vendor"
        yield PLOTLY_FILE.name, storage
