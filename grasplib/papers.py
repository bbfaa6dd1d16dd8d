"""The published numbers of the four papers grasplib reproduces, as the papers print them.

Every notebook or report that prints a paper's number beside ours takes it from here, so a number is typed once.
Each constant says where it comes from (table or section) and the paper's protocol (data, split, metric). Values
are percentages unless the name or comment says otherwise, with the paper's rounding; the texts in
``../shared/papers/`` are machine transcriptions, so each table was read against the paper's prose, and where
the two disagree the comment says so. Nothing here is computed from anything else.
"""

from __future__ import annotations

from typing import NamedTuple

# ---------------------------------------------------------------------------------------------------------------
# Jiang, Moseson, Saxena 2011, "Efficient Grasping from RGBD Images" (ICRA)
# ---------------------------------------------------------------------------------------------------------------


class PointRect(NamedTuple):
    """One cell of Jiang 2011 Table I: % correct by the point metric and by the rectangle metric."""

    point: float
    rectangle: float


# Table I columns, in the paper's order, as (our detector name, training). "object-specific": trained only on the
# tested object's category; "general": trained on every category (the paper's only general-training column).
JIANG2011_TABLE1_COLUMNS: tuple[tuple[str, str], ...] = (
    ("jiang2011-one-step-rgb", "object-specific"),
    ("jiang2011-two-step-rgb", "object-specific"),
    ("jiang2011-two-step-rgbd", "object-specific"),
    ("jiang2011-two-step-rgbd", "general"),
)

# Jiang 2011 Table I (§VII-A, offline): their own images, trained on 194, tested on 128 images of 9 categories;
# top-1 % correct by the point metric (its distance threshold is not stated) and by the rectangle metric (§VI).
# One row per category, one PointRect per column of JIANG2011_TABLE1_COLUMNS. "Average" is the plain mean over the
# 9 categories (it checks against the rows). Printed as is: Pencil Bag under general training has point 88.8 below
# rectangle 100.0.
JIANG2011_TABLE1: dict[str, tuple[PointRect, ...]] = {
    "Martini": (PointRect(77.5, 75.0), PointRect(85.0, 80.0), PointRect(87.5, 87.5), PointRect(95.0, 92.5)),
    "Marker": (PointRect(93.1, 79.3), PointRect(93.1, 93.1), PointRect(96.6, 89.7), PointRect(100.0, 100.0)),
    "Pencil Bag": (PointRect(77.8, 66.7), PointRect(88.9, 88.9), PointRect(100.0, 100.0), PointRect(88.8, 100.0)),
    "Dumbbell": (PointRect(100.0, 66.7), PointRect(100.0, 77.8), PointRect(100.0, 100.0), PointRect(100.0, 100.0)),
    "Screwdriver": (PointRect(87.5, 75.0), PointRect(93.8, 87.5), PointRect(100.0, 81.3), PointRect(100.0, 87.5)),
    "Brush": (PointRect(100.0, 81.8), PointRect(90.9, 81.8), PointRect(100.0, 100.0), PointRect(100.0, 90.9)),
    "Black Container": (PointRect(100.0, 75.0), PointRect(100.0, 75.0), PointRect(100.0, 100.0),
                        PointRect(100.0, 100.0)),
    "Red Lid": (PointRect(66.7, 66.7), PointRect(100.0, 100.0), PointRect(100.0, 100.0), PointRect(100.0, 100.0)),
    "White Box": (PointRect(85.7, 85.7), PointRect(100.0, 85.7), PointRect(100.0, 100.0), PointRect(100.0, 100.0)),
    "Average": (PointRect(87.6, 74.7), PointRect(94.6, 85.5), PointRect(98.2, 95.4), PointRect(98.2, 96.8)),
}

# Jiang 2011 Table I's "Average" row keyed by our detector names (the general-training column as
# "<name> (general)"), with the training it used: what notebook 04 prints beside its own Table I.
JIANG2011_TABLE1_AVERAGE: dict[str, dict] = {
    "jiang2011-one-step-rgb": {"point": 87.6, "rectangle": 74.7, "training": "object-specific"},
    "jiang2011-two-step-rgb": {"point": 94.6, "rectangle": 85.5, "training": "object-specific"},
    "jiang2011-two-step-rgbd": {"point": 98.2, "rectangle": 95.4, "training": "object-specific"},
    "jiang2011-two-step-rgbd (general)": {"point": 98.2, "rectangle": 96.8, "training": "general"},
}

# Not from Jiang 2011 itself: what later work reports for Jiang 2011's method on the full Cornell set (885 images)
# by the Cornell metric, 5-fold cross-validation, image-wise and object-wise splits (Lenz, Lee, Saxena 2015, its
# comparison table; repeated by Redmon & Angelova 2015). That paper is not among the shared texts.
JIANG2011_LATER_WORK_CORNELL: dict[str, float] = {"image-wise": 60.5, "object-wise": 58.3}


class RobotRates(NamedTuple):
    """One row of Jiang 2011 Table II: % of trials with a correct prediction, a successful reach, a held grasp."""

    prediction: float
    reaching: float
    holding: float


# Jiang 2011 Table II (§VII-B): their real robot (one image with depth from the arm's camera, top-ranked rectangle
# of the two-step RGB-D detector, general training), 12 objects absent from the training set. Prediction correct by
# the rectangle metric; reaching without hitting the object; grasp, lift 20 cm and hold for at least 30 s (footnote
# 3). Trials per object are not stated. "Total" is the plain mean over the 12 objects (it checks against the rows).
# Printed as is: Shoes has reaching 67 above prediction 50.
JIANG2011_TABLE2: dict[str, RobotRates] = {
    "Martini": RobotRates(100, 100, 100),
    "Markers": RobotRates(80, 80, 80),
    "Red Lid": RobotRates(100, 100, 100),
    "Wire Stripper": RobotRates(100, 100, 100),
    "Screwdrivers": RobotRates(89, 78, 78),
    "Pencil Bag": RobotRates(100, 100, 100),
    "Plastic Case": RobotRates(100, 100, 100),
    "Book Stand": RobotRates(100, 100, 50),
    "Glove": RobotRates(100, 100, 100),
    "Window Wiper": RobotRates(80, 80, 80),
    "Blue Foam": RobotRates(100, 100, 100),
    "Shoes": RobotRates(50, 67, 67),
    "Total": RobotRates(91.6, 92.1, 87.9),
}

# ---------------------------------------------------------------------------------------------------------------
# Zhang, Li, Feng, Yang 2019, "Robotic grasp detection based on image processing and random forest"
# ---------------------------------------------------------------------------------------------------------------


class ZhangTrial(NamedTuple):
    """One row of Zhang 2019 Table 1."""

    scene: str  # "single object" or "multiple objects"
    objects: str  # the object, or how many objects are on the table
    attempts: int  # "Grasp attempts" (rounds of table clearing for the multiple-object rows, §4.2)
    no_rf: float  # % grasp success, a random candidate of the morphological generator (no random forest)
    with_rf: float  # % grasp success, the random forest's best candidate
    detection_time_s: float  # average detection time, seconds


# Zhang 2019 Table 1 (§3.2.2, §4.1–4.2): Baxter robot, Kinect V2, novel objects (not in Cornell), 15 attempts per
# row; the multiple-object rows are 15 rounds of clearing a table of 5 or 8 objects. The paper prints two rows
# "8 objects" (different object sets). Detection on an Intel i5-6400 CPU in Matlab 2014B.
ZHANG2019_TABLE1: tuple[ZhangTrial, ...] = (
    ZhangTrial("single object", "pen", 15, 86.7, 100, 0.02),
    ZhangTrial("single object", "cable", 15, 73.3, 100, 0.033),
    ZhangTrial("single object", "knife", 15, 80.0, 100, 0.032),
    ZhangTrial("single object", "tape", 15, 93.3, 100, 0.045),
    ZhangTrial("single object", "bottle", 15, 73.3, 93.3, 0.031),
    ZhangTrial("single object", "grip exerciser", 15, 73.3, 93.3, 0.047),
    ZhangTrial("single object", "scissor", 15, 66.7, 86.7, 0.05),
    ZhangTrial("single object", "stapler", 15, 80.0, 93.3, 0.05),
    ZhangTrial("single object", "wire nipper", 15, 73.3, 86.7, 0.063),
    ZhangTrial("single object", "plier", 15, 66.7, 86.7, 0.04),
    ZhangTrial("multiple objects", "5 objects", 15, 85.3, 100, 0.129),
    ZhangTrial("multiple objects", "8 objects", 15, 82.5, 93.8, 0.289),
    ZhangTrial("multiple objects", "8 objects", 15, 70.8, 87.5, 0.32),
)

# Zhang 2019 §4.2 (and abstract, conclusion): "by calculating the average" of Table 1, grasp success without and with
# the random forest. As printed; neither the plain mean of the 13 rows (77.3 / 94.0) nor a mean weighted by
# grasps gives exactly these, and the paper does not say how they were averaged.
ZHANG2019_TABLE1_AVERAGE: dict[str, float] = {"no_rf": 79.12, "with_rf": 93.1}

# Zhang 2019 Table 2 (§4.1): accuracy on the Cornell Grasping Dataset (the paper says every model was trained on
# it; split and metric not stated) and speed in frames per second, as Zhang prints them. Bracketed numbers are
# Zhang's references: [16] Jiang 2011, [19] Lenz 2015, [34] Redmon & Angelova 2015, [18] Kumra & Kanan 2017,
# [14] Guo et al. 2016. ZF-net's speed is printed as "_" (not given): None. "Ours" is the random forest on
# Zhang's candidates (94.26 % is also the abstract's figure, 28 fps its detection speed). Two rows disagree with
# other sources, kept as printed: Zhang's own §2 says [34] ran at 13 frames per second (the table: 3.31), and
# Jiang 2011 reports no figure on the Cornell set (later work gives 60.5 / 58.3 %, JIANG2011_LATER_WORK_CORNELL;
# the table: 89.6).
ZHANG2019_TABLE2: dict[str, tuple[float, float | None]] = {
    "Two-step learning [16]": (89.6, 0.02),
    "SAE [19]": (93.7, 0.07),
    "CNN [34]": (88.0, 3.31),
    "2 × ResNet-50 [18]": (89.2, 16.03),
    "ZF-net [14]": (93.2, None),
    "Ours": (94.26, 28),
}

# ---------------------------------------------------------------------------------------------------------------
# Le, Kamm, Kara, Ng 2010, "Learning to grasp objects with multiple contact points" (ICRA)
# ---------------------------------------------------------------------------------------------------------------

# Le 2010 Table I (§VIII-A, offline): 8 scenes of wooden blocks and boxes, 420 candidate triples (three contact
# points, Barrett hand); 6 scenes / 336 candidates for training, 2 scenes / 84 for a hold-out test; linear models.
# Classification accuracy and NDCG over the top 10 (NDCG_10) of a ranking SVM trained to optimise each.
LE2010_TABLE1: dict[str, dict[str, float]] = {
    "optimize classification accuracy": {"accuracy": 93.67, "ndcg10": 83.27},
    "optimize NDCG": {"accuracy": 91.43, "ndcg10": 88.52},
}

# Le 2010 Table II (§VIII-A): the same hold-out test; the "previous method" [2] (a single-point classifier extended
# to power grasps with depth, then a motion planner; its point turned into a triple by the planner; trained
# optimising NDCG, footnote 6) against Le's. The transcription has no reference list: by its description and its
# objects (helmet, foam, robot arm link, CD container), [2] is Saxena, Wong, Ng 2008.
LE2010_TABLE2: dict[str, dict[str, float]] = {
    "previous method": {"accuracy": 76.21, "ndcg10": 72.04},
    "our method": {"accuracy": 91.43, "ndcg10": 88.52},
}

# Le 2010 Table III (§VIII-B): STAIR2 robot, novel objects, 20 trials per object, success = grasped and moved to the
# bin; % success as (previous method, Le's). The last row is the mean ± sample standard deviation over the 8 objects
# (it checks against the rows). The prose says Le's method is better "for 8 out of 9 objects", but the table has 8
# objects and Le's method is better on 7 of them (not on Helmet).
LE2010_TABLE3: dict[str, tuple[float, float]] = {
    "Football": (50, 70),
    "Cup": (70, 85),
    "Mug": (80, 90),
    "CD Holder": (75, 95),
    "Wooden robot arm link": (70, 80),
    "Foam (deformable)": (70, 85),
    "Nerf gun": (50, 75),
    "Helmet": (90, 75),
}
LE2010_TABLE3_MEAN_STD: dict[str, tuple[float, float]] = {
    "previous method": (69.37, 13.74),
    "our method": (81.87, 8.42),
}

# Le 2010 §VIII-C (prose, no table): clearing desks of 2 to 8 objects, first attempt per object, 10 trials per
# method: "around" 80 % for Le's method, 70 % for the previous one.
LE2010_DESK_CLEARING: dict[str, float] = {"previous method": 70, "our method": 80}

# ---------------------------------------------------------------------------------------------------------------
# Saxena, Wong, Ng 2008, "Learning Grasp Strategies with Partial Shape Information" (AAAI)
# ---------------------------------------------------------------------------------------------------------------

# Saxena 2008 Table 1: STAIR 2 (7-dof arm, three-fingered hand), single novel objects placed at random, 150 trials
# over 13 classes (10–20 trials a class; the per-class counts are not printed). Per class: size (small fits in the
# hand, medium 1.5–3× the hand, large otherwise; footnote 2), % "prediction" (final grasp and plan good) and
# % "grasp success" (picked up).
SAXENA2008_TABLE1: dict[str, tuple[str, float, float]] = {
    "Ball": ("small", 80, 80),
    "Apple": ("small", 90, 80),
    "Gamepad": ("small", 85, 80),
    "CD container": ("small", 70, 60),
    "Helmet": ("medium", 100, 100),
    "Ski boot": ("medium", 80, 80),
    "Plate bundle": ("medium", 100, 80),
    "Box": ("medium", 90, 90),
    "Robot arm link": ("medium", 90, 80),
    "Cardboard tube": ("large", 70, 65),
    "Foam": ("large", 60, 60),
    "Styrofoam": ("large", 80, 70),
    "Coil of wire": ("large", 70, 70),
}
# Saxena 2008, the prose under Table 1: over the 150 trials, prediction 81.3 % and grasp success 76 % (weighted by
# the unprinted trial counts, so not the plain mean of the rows, 81.9 / 76.5); medium objects 92 % and 86 % (the
# plain mean of the 5 medium rows).
SAXENA2008_TABLE1_AVERAGE: dict[str, dict[str, float]] = {
    "all": {"prediction": 81.3, "grasp_success": 76},
    "medium": {"prediction": 92, "grasp_success": 86},
}

# Saxena 2008 Table 2: STAIR 2 in clutter (more than five objects at random, touching), 40 trials: (environment,
# object) → (% prediction, % grasp success). The prose gives 75 % success overall, and below 5 % for the 2-d
# image-only method of Saxena et al. with PRM planning.
SAXENA2008_TABLE2: dict[tuple[str, str], tuple[float, float]] = {
    ("terrain", "tube"): (87.5, 75),
    ("terrain", "rock"): (100, 75),
    ("kitchen", "plate"): (87.5, 75),
    ("kitchen", "bowl"): (75, 75),
}
SAXENA2008_CLUTTER_SUCCESS = 75

# Saxena 2008 Table 3: STAIR 1 (5-dof arm, parallel-plate gripper) unloading a cluttered dishwasher (3 or more
# objects at random), 50 trials: object class → (% prediction good, % actual success). No overall figure printed.
SAXENA2008_TABLE3: dict[str, tuple[float, float]] = {
    "plate": (100, 85),
    "bowl": (80, 75),
    "mug": (80, 60),
}


def jiang2011_table1(method: str, training: str) -> dict[str, PointRect]:
    """One column of Jiang 2011 Table I, ``{category: PointRect}`` (with ``"Average"``), by our detector name and
    training (``"object-specific"`` or ``"general"``); ``KeyError`` names the columns the paper has."""
    try:
        j = JIANG2011_TABLE1_COLUMNS.index((method, training))
    except ValueError:
        raise KeyError(f"Jiang 2011 Table I has no column ({method!r}, {training!r}); it has "
                       f"{list(JIANG2011_TABLE1_COLUMNS)}") from None
    return {category: row[j] for category, row in JIANG2011_TABLE1.items()}
