"""``box_field``: a cell takes a box's value exactly when its centre lies inside the (grown) box,
checked against shapely polygons; overlaps go to the nearest centre."""

import numpy as np
import pytest
import torch
from shapely.geometry import Point, Polygon

from latcoop.core.errors import DataError
from latcoop.geometry.boxes import corners
from latcoop.geometry.raster import box_field

SIZE, RANGE = (16, 16), 16.0  # 2 m cells


def inside_by_shapely(box: torch.Tensor, margin: float) -> np.ndarray:
    grown = box.clone()
    grown[2:4] += 2 * margin
    polygon = Polygon(corners(grown[None])[0].tolist())
    cell = 2 * RANGE / SIZE[1]
    out = np.zeros(SIZE, dtype=bool)
    for row in range(SIZE[0]):
        for col in range(SIZE[1]):
            out[row, col] = polygon.covers(Point((col + 0.5) * cell - RANGE, (row + 0.5) * cell - RANGE))
    return out


@pytest.mark.parametrize("margin", [0.0, 1.0])
def test_cells_inside_rotated_boxes_match_shapely(margin):
    torch.manual_seed(3)
    boxes = torch.cat([torch.rand(1, 6, 2) * 24 - 12, torch.rand(1, 6, 1) * 3 + 3, torch.rand(1, 6, 1) + 1.5, torch.rand(1, 6, 1) * 6 - 3], -1)
    values = torch.arange(1.0, 7.0).view(1, 6, 1)
    for i in range(6):  # one box at a time: coverage equals shapely's
        mask = torch.zeros(1, 6, dtype=torch.bool)
        mask[0, i] = True
        field, covered = box_field(boxes, values, mask, SIZE, RANGE, margin)
        expected = inside_by_shapely(boxes[0, i], margin)
        assert np.array_equal(covered[0, 0].numpy(), expected)
        assert torch.all(field[0, 0][covered[0, 0]] == i + 1) and torch.all(field[0, 0][~covered[0, 0]] == 0)


def test_overlap_goes_to_the_nearest_centre_and_masked_boxes_draw_nothing():
    boxes = torch.tensor([[[1.0, 1.0, 8.0, 2.0, 0.0], [5.0, 1.0, 8.0, 2.0, 0.0], [-9.0, -9.0, 4.0, 2.0, 0.0]]])
    values = torch.tensor([[[1.0], [2.0], [3.0]]])
    field, covered = box_field(boxes, values, torch.tensor([[True, True, False]]), SIZE, RANGE)
    row = 8  # the cells of centre y = 1
    assert field[0, 0, row, 8].item() == 1.0  # x = 1: box 0's centre
    assert field[0, 0, row, 10].item() == 2.0  # x = 5: box 1's centre
    assert not covered[0, 0, :6, :6].any()  # the masked box


def test_wrong_shapes_are_one_line():
    with pytest.raises(DataError, match="box_field needs"):
        box_field(torch.zeros(1, 2, 4), torch.zeros(1, 2, 1), torch.ones(1, 2, dtype=torch.bool), SIZE, RANGE)
