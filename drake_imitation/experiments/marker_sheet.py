"""Printable marker sheets: every marker of a rig file to scale on A4
pages (`drake-imitation markers --rig RIG.yaml -o sheet.pdf`).

Each marker is drawn with its black square exactly `size` wide, in a
white quiet zone of one cell, inside a thin grey cut line, and labelled
with its id and where it goes. Every page carries a 10 cm scale bar: print
at 100 % ("actual size") and measure it.
"""

import matplotlib

matplotlib.use("Agg")

import cv2  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.backends.backend_pdf import PdfPages  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from drake_imitation.core.capture.dictionaries import (  # noqa: E402
    get_dictionary,
    texture_cells,
)
from drake_imitation.core.capture.rig_file import ARM_SEGMENTS  # noqa: E402
from drake_imitation.core.io.atomic_files import atomic_path  # noqa: E402

#: A4, millimetres, and the margin kept clear.
PAGE_MM = (210.0, 297.0)
MARGIN_MM = 12.0
#: Space kept for the label under each marker, and between markers, mm.
LABEL_MM = 6.0
GAP_MM = 4.0
SCALE_BAR_MM = 100.0


def rig_markers(rig):
    """[(id, size m, label)] of every marker of a `rig_file.Rig`."""
    out = []
    for name, compound in rig.marker_set.compounds.items():
        where = f"arm {name}" if name in ARM_SEGMENTS else name
        for i in compound.ids:
            out.append((i, compound.lengths[i], where))
    for i in rig.world.ids:
        out.append((i, rig.world.lengths[i], "world (table)"))
    return sorted(out)


def layout(markers):
    """Pages of [(id, size, label, x mm, y mm of the cut square's bottom
    left, cut side mm)], packed in rows."""
    pages, page, x, y, row = [], [], MARGIN_MM, None, 0.0
    top = PAGE_MM[1] - MARGIN_MM - 10.0  # below the title line
    bottom = MARGIN_MM + 14.0  # above the scale bar
    y = top
    for i, size, label, cell in markers:
        side = size * 1000.0 * cell
        if x + side > PAGE_MM[0] - MARGIN_MM:
            x, y, row = MARGIN_MM, y - row - LABEL_MM - GAP_MM, 0.0
        if y - side < bottom:
            pages.append(page)
            page, x, y, row = [], MARGIN_MM, top, 0.0
        page.append((i, size, label, x, y - side, side))
        x += side + GAP_MM
        row = max(row, side)
    if page:
        pages.append(page)
    return pages


def write_marker_sheet(rig, path):
    """Writes the rig's markers as a PDF of A4 pages; returns the page
    count.

    Raises:
        ImitationError: A marker larger than the printable width.
    """
    from drake_imitation.errors import CaptureError

    dictionary = get_dictionary(rig.marker_set.dictionary)
    inner, total = texture_cells(rig.marker_set.dictionary)
    cell = total / inner  # quiet zone: one cell each side
    markers = []
    for i, size, label in rig_markers(rig):
        if size * 1000.0 * cell > PAGE_MM[0] - 2 * MARGIN_MM:
            raise CaptureError(
                f"{rig.source}: marker {i} ({size * 100:.1f} cm) does not "
                f"fit on an A4 page"
            )
        markers.append((i, size, label, cell))
    pages = layout(markers)
    w, h = (v / 25.4 for v in PAGE_MM)
    with atomic_path(path) as tmp, PdfPages(tmp) as pdf:
        for number, page in enumerate(pages, start=1):
            figure = Figure(figsize=(w, h))
            title = figure.add_axes([0, 0, 1, 1])
            title.set_axis_off()
            title.set_xlim(0, PAGE_MM[0])
            title.set_ylim(0, PAGE_MM[1])
            title.text(
                MARGIN_MM,
                PAGE_MM[1] - MARGIN_MM,
                f"{rig.marker_set.dictionary} markers of {rig.source} "
                f"(page {number} of {len(pages)}): print at 100 %, cut on "
                "the grey lines",
                fontsize=8,
                va="top",
            )
            for i, size, label, x, y, side in page:
                pixels = 40 * inner
                image = cv2.aruco.generateImageMarker(dictionary, i, pixels)
                quiet = (pixels * (cell - 1) / 2) / pixels * size * 1000.0
                black = size * 1000.0
                ax = figure.add_axes(
                    [
                        (x + quiet) / PAGE_MM[0],
                        (y + quiet) / PAGE_MM[1],
                        black / PAGE_MM[0],
                        black / PAGE_MM[1],
                    ]
                )
                ax.imshow(
                    image,
                    cmap="gray",
                    vmin=0,
                    vmax=255,
                    interpolation="nearest",
                )
                ax.set_axis_off()
                title.add_patch(
                    matplotlib.patches.Rectangle(
                        (x, y), side, side, fill=False, lw=0.3, ec="0.6"
                    )
                )
                title.text(
                    x,
                    y - 1.5,
                    f"id {i}  {label}  {size * 100:g} cm",
                    fontsize=6,
                    va="top",
                )
            y0 = MARGIN_MM + 4.0
            title.plot(
                [MARGIN_MM, MARGIN_MM + SCALE_BAR_MM], [y0, y0], "k-", lw=1.0
            )
            for t in np.arange(0, SCALE_BAR_MM + 1, 10):
                title.plot(
                    [MARGIN_MM + t] * 2, [y0, y0 + (2.5 if t % 50 else 4)], "k-"
                )
            title.text(
                MARGIN_MM + SCALE_BAR_MM + 3,
                y0,
                "10 cm: measure this bar to check the print's scale",
                fontsize=7,
                va="center",
            )
            pdf.savefig(figure)
    return len(pages)
