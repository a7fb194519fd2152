"""The page's files, read once at start and served from memory (plain Python, no path from the URL
ever reaches the file system)."""
from __future__ import annotations

import os
from typing import Dict, Optional, Tuple
from urllib.parse import urlsplit

STATIC_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'static')
MIME = {'.html': 'text/html; charset=utf-8', '.js': 'text/javascript; charset=utf-8',
        '.css': 'text/css; charset=utf-8', '.png': 'image/png', '.svg': 'image/svg+xml',
        '.ico': 'image/x-icon', '.txt': 'text/plain; charset=utf-8', '.md': 'text/plain; charset=utf-8'}


def load_static(root: str = STATIC_DIR) -> Dict[str, Tuple[bytes, str]]:
    """URL path ('/console.js') -> (bytes, content type) for every servable file under root."""
    files: Dict[str, Tuple[bytes, str]] = {}
    for folder, _dirs, names in os.walk(root):
        for name in names:
            ext = os.path.splitext(name)[1].lower()
            if ext not in MIME:
                continue
            full = os.path.join(folder, name)
            rel = os.path.relpath(full, root).replace(os.sep, '/')
            with open(full, 'rb') as f:
                files['/' + rel] = (f.read(), MIME[ext])
    if '/index.html' in files:
        files['/'] = files['/index.html']
    return files


def lookup(files: Dict[str, Tuple[bytes, str]], path: str) -> Optional[Tuple[bytes, str]]:
    return files.get(urlsplit(path).path)
