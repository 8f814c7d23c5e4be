"""``GET /map``: a self-contained map page that calls the API (no external scripts or tiles,
so it works offline); ``GET /`` redirects to it."""

from __future__ import annotations

from functools import cache
from pathlib import Path

from fastapi import APIRouter
from fastapi.responses import HTMLResponse, RedirectResponse

router = APIRouter(tags=["map"])
PAGE = Path(__file__).with_name("static") / "map.html"


@cache
def _page() -> str:
    return PAGE.read_text(encoding="utf-8")


@router.get("/map", response_class=HTMLResponse, summary="Map page: click origin and destination")
def map_page() -> HTMLResponse:
    return HTMLResponse(_page())


@router.get("/", include_in_schema=False)
def root() -> RedirectResponse:
    return RedirectResponse("/map")
