"""The code kinds behind one protocol (``hct.Code``: bytes, distance, similarity, Index).

- :mod:`hct.codes.hull`: the paper's Hull Census Transform of keypoints (``hct.encode``).
"""
