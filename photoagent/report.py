"""Pictures people look at: contact sheets (and, later, the HTML report)."""

from __future__ import annotations

import numpy as np


def contact_sheet(
    tiles: list[tuple[str, np.ndarray]], columns: int = 4, tile_width: int = 320
) -> np.ndarray:
    """Tile labelled RGB images [H, W, 3] into one RGB image, each scaled to `tile_width`."""
    import cv2

    if not tiles:
        raise ValueError("contact_sheet: no images")
    h0, w0 = tiles[0][1].shape[:2]
    tile_height = round(tile_width * h0 / w0)
    cells = []
    for label, rgb in tiles:
        cell = cv2.resize(rgb, (tile_width, tile_height), interpolation=cv2.INTER_AREA)
        cv2.rectangle(cell, (0, 0), (tile_width, 22), (255, 255, 255), -1)
        cv2.putText(cell, label, (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1,
                    cv2.LINE_AA)
        cells.append(cell)
    while len(cells) % columns:
        cells.append(np.full_like(cells[0], 255))
    rows = [np.hstack(cells[i:i + columns]) for i in range(0, len(cells), columns)]
    return np.vstack(rows)
