"""The thesis's published figures (Y. Li, Human Motion Prediction, 2020) that the
shipped models are measured against. Euler-angle error unless named ``*_MM``.

Keys are the data sets' action names; values are lists over the horizons in
``*_HORIZONS``. Only what the tables print is here (the 11 H3.6M actions this
project's data can evaluate, plus the rest where the thesis gives them).
"""

SHORT_HORIZONS = (80, 160, 320, 400)
LONG_HORIZONS_H36M = (560, 840, 1000)
LONG_HORIZONS_CMU = (560, 720, 840, 1000)

# Tables 3.2 / 3.3 (CHA) and 4.1 / 4.2 (DGCN), H3.6M, 80 / 160 / 320 / 400 ms.
H36M_SHORT = {
    "cha": {
        "walking": [0.27, 0.45, 0.65, 0.74], "eating": [0.20, 0.34, 0.53, 0.66],
        "smoking": [0.26, 0.48, 0.89, 0.93], "greeting": [0.53, 0.87, 1.28, 1.44],
        "phoning": [0.60, 1.12, 1.51, 1.64], "posing": [0.27, 0.56, 1.16, 1.41],
        "purchases": [0.60, 0.84, 1.10, 1.15], "sitting": [0.40, 0.64, 1.03, 1.21],
        "takingphoto": [0.26, 0.51, 0.80, 0.93], "walkingdog": [0.54, 0.90, 1.24, 1.38],
        "walkingtogether": [0.26, 0.53, 0.75, 0.80],
    },
    "dgcn": {
        "walking": [0.20, 0.32, 0.54, 0.61], "eating": [0.18, 0.32, 0.54, 0.66],
        "smoking": [0.22, 0.41, 0.87, 0.83], "greeting": [0.37, 0.65, 1.10, 1.30],
        "phoning": [0.57, 1.04, 1.46, 1.59], "posing": [0.39, 1.03, 1.87, 2.19],
        "purchases": [0.60, 1.24, 1.84, 2.00], "sitting": [0.29, 0.49, 0.86, 1.05],
        "takingphoto": [0.15, 0.36, 0.59, 0.71], "walkingdog": [0.67, 1.03, 1.95, 2.32],
        "walkingtogether": [0.15, 0.32, 0.52, 0.60],
    },
}

# Table 3.4: CHA, H3.6M, 560 / 840 / 1000 ms.
H36M_LONG = {
    "cha": {
        "walking": [0.84, 0.91, 0.92], "eating": [0.82, 1.02, 1.21], "smoking": [1.02, 1.35, 1.66],
        "greeting": [1.72, 1.82, 1.83], "phoning": [1.58, 1.91, 2.03], "posing": [1.72, 2.15, 2.40],
        "purchases": [1.55, 1.84, 2.33], "sitting": [1.34, 1.59, 1.67],
        "takingphoto": [1.06, 1.19, 1.27], "walkingdog": [1.65, 1.86, 1.90],
        "walkingtogether": [0.88, 0.99, 1.32],
    },
}

# Tables 4.1 / 4.2: DGCN in 3D, H3.6M, mm.
H36M_SHORT_MM = {
    "dgcn3d": {
        "walking": [8.4, 15.3, 28.3, 33.2], "eating": [8.6, 18.2, 38.3, 46.5],
        "smoking": [6.9, 13.4, 24.2, 29.0], "greeting": [14.0, 29.8, 71.9, 87.4],
        "phoning": [11.3, 19.1, 35.8, 40.4], "posing": [8.0, 22.8, 65.5, 82.1],
        "purchases": [21.6, 40.5, 67.1, 78.0], "sitting": [10.7, 25.0, 53.2, 66.6],
        "takingphoto": [6.8, 15.6, 40.7, 52.9], "walkingdog": [22.8, 48.3, 95.8, 116.3],
        "walkingtogether": [8.3, 18.2, 34.2, 43.1],
    },
}

# Tables 3.5 / 3.6 (CHA, 80..1000 ms) and 4.3 (DGCN, 80..400 ms), CMU.
CMU_SHORT = {
    "cha": {
        "basketball": [0.37, 0.61, 0.97, 1.07], "basketball_signal": [0.27, 0.50, 0.89, 1.05],
        "directing_traffic": [0.24, 0.49, 0.79, 0.92], "jumping": [0.41, 0.66, 1.46, 1.66],
        "running": [0.29, 0.44, 0.53, 0.56], "soccer": [0.23, 0.42, 0.81, 0.95],
        "walking": [0.33, 0.43, 0.45, 0.50], "washwindow": [0.28, 0.44, 0.74, 0.94],
    },
    "dgcn": {
        "basketball": [0.31, 0.49, 0.85, 1.04], "basketball_signal": [0.09, 0.16, 0.34, 0.44],
        "directing_traffic": [0.17, 0.33, 0.50, 0.60], "jumping": [0.33, 0.70, 1.74, 1.63],
        "running": [0.24, 0.35, 0.43, 0.49], "soccer": [0.16, 0.30, 0.70, 0.84],
        "walking": [0.30, 0.40, 0.38, 0.45], "washwindow": [0.21, 0.29, 0.60, 0.78],
    },
}
CMU_LONG = {
    "cha": {
        "basketball": [1.21, 1.37, 1.47, 1.54], "basketball_signal": [1.30, 1.44, 1.47, 1.52],
        "directing_traffic": [1.49, 1.70, 1.80, 1.97], "jumping": [1.91, 1.94, 2.20, 2.10],
        "running": [0.56, 0.59, 0.57, 0.55], "soccer": [1.19, 1.36, 1.39, 1.47],
        "walking": [0.58, 0.68, 0.77, 0.78], "washwindow": [1.17, 1.21, 1.37, 1.32],
    },
}
CMU_SHORT_MM = {
    "dgcn3d": {
        "basketball": [10.5, 19.0, 38.9, 49.0], "basketball_signal": [2.3, 4.4, 10.1, 13.9],
        "directing_traffic": [6.0, 12.4, 30.1, 38.8], "jumping": [12.0, 27.0, 70.7, 94.6],
        "running": [20.5, 32.3, 49.5, 54.7], "soccer": [9.8, 21.9, 49.1, 63.2],
        "walking": [5.7, 10.2, 18.4, 21.1], "washwindow": [4.9, 10.1, 27.9, 37.2],
    },
}


def published(kind: str, dataset: str, metric: str) -> dict[str, dict[str, float]]:
    """{action: {horizon ms (str): value}} of the thesis for a model kind, data set and
    metric (``euler`` for cha / dgcn, ``mpjpe`` for dgcn3d); empty where none."""
    tables = {
        ("h36m", "euler"): [(H36M_SHORT, SHORT_HORIZONS), (H36M_LONG, LONG_HORIZONS_H36M)],
        ("cmu", "euler"): [(CMU_SHORT, SHORT_HORIZONS), (CMU_LONG, LONG_HORIZONS_CMU)],
        ("h36m", "mpjpe"): [(H36M_SHORT_MM, SHORT_HORIZONS)],
        ("cmu", "mpjpe"): [(CMU_SHORT_MM, SHORT_HORIZONS)],
    }[(dataset, metric)]
    out: dict[str, dict[str, float]] = {}
    for table, horizons in tables:
        for action, values in table.get(kind, {}).items():
            row = {str(h): v for h, v in zip(horizons, values, strict=True)}
            out.setdefault(action, {}).update(row)
    return out
