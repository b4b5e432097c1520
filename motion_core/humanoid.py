"""Which bones of any humanoid rig stand for which body parts, and so for which
canonical joints (numpy and the standard library; no bpy).

Game engines map humanoid avatars from the bones alone; this module does the
same in two passes and combines them:

* **Structure** (no names at all), from the hierarchy and the rest pose
  (:class:`RigBones`: heads and tails in armature space). A *limb* is a child
  chain of at least three real segments; two children of one bone whose first
  three segments are about as long are a *pair* (two do when the chain ends in a
  bone named a foot or hand: a foot without toes, a mere point). The legs are the
  pair whose bone (the pelvis) lies below the arms' pair along the spine; the arms' bone
  (the chest) also carries the neck/head branch; the hips are the common
  ancestor of both pairs (the pelvis itself, or the bone the spine and the
  pelvis hang from). Down is from the arms towards the legs, so the rig's own
  axes and its world orientation do not matter. The ankle is the first leg
  joint within a quarter of the leg's drop from the floor, the knee splits hip
  to ankle most evenly (which also finds a separate hip-joint bone such as
  CMU's ``LHipJoint``); the wrist is where the fingers branch, the elbow
  splits shoulder to wrist most evenly. The character faces where its toes
  point (else where its knees bend, else the caller's ``forward``), its left is
  up x forward, and each limb of a pair gets the side its bones lie on. Bones
  off these chains (twist and roll bones, IK and pole targets, props, face
  bones, root or ground bones above the hips) are never used; body parts the
  rig lacks (a neck, a second spine bone) stay unmapped.
* **Detached ends.** Game rigs often parent IK-driven feet or hands to the root
  or a control bone. A sided bone named a foot (hand) with no bone named for a
  limb above it counts, for the structure, as the child of the childless bone
  whose end its head lies on (:func:`_reattach_ends`); the roles keep the bones
  and a note says so.
* **Names** (:func:`read_bone_name`): a vocabulary of synonyms (``thigh``,
  ``upleg``, ``femur``, ``lHip``; ``calf``, ``shin``, ``knee``; ...), sides as
  any of ``Left``/``Right``/``L``/``R`` words, ``l`` before a capital
  (``lShldrBend``), an ``l``/``r`` glued to a known word (``lfemur``), suffixes
  (``thigh.L``, ``UpperLegL``), namespaces (``mixamorig:``, ``Armature|``) and
  ``DEF-``/``Bip01`` prefixes dropped.

Structure decides the chains and the segments of every limb; names decide what
the geometry cannot (the sides of limbs that coincide in the rest pose, or a
side the names contradict), move the hips, chest and head along the spine to
bones named ``pelvis``, ``neck`` or ``head`` (3ds Max Biped hangs its arms off
``Bip01 Neck``), and confirm the rest. Every role, and so every canonical joint,
carries how it was decided: :data:`AGREE`, :data:`STRUCTURE`, :data:`NAMES` or
:data:`GUESS`. A rig that is not a humanoid (a quadruped, a plain chain, one
leg) raises :class:`NotHumanoidError` saying why.

:meth:`Humanoid.joints` turns the roles into a ``{canonical joint: bone}``
mapping for ``"h36m"`` or ``"cmu"`` (the rules are :data:`CANONICAL_ROLES`).
"""

from __future__ import annotations

import functools
import re
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from motion_core.retarget import bone_order
from motion_core.skeleton import ancestors, get_skeleton

# How a role (and the canonical joint that comes from it) was decided, surest first.
AGREE = "names+structure"
STRUCTURE = "structure"
NAMES = "names"
GUESS = "guess"
LEVELS = (AGREE, STRUCTURE, NAMES, GUESS)
SIDES = ("left", "right")


class NotHumanoidError(ValueError):
    """The bones do not form a humanoid; the message says what is missing."""


# ---- names -------------------------------------------------------------------------
@dataclass(frozen=True)
class NameReading:
    """What a bone name says: ``side`` ("left", "right" or ""), the roles it may
    stand for (likeliest first; empty for helpers and unknown words)."""

    side: str
    roles: tuple[str, ...]


_TOKEN = re.compile(r"[A-Z]+(?=[A-Z][a-z])|[A-Z]?[a-z]+|[A-Z]+|\d+")
_SIDE_WORDS = {"l": "left", "left": "left", "r": "right", "right": "right"}
_PREFIXES = {"def", "org", "bip", "mixamorig", "cc", "base", "rig", "jnt", "bn"}
_HELPERS = {
    "twist", "roll", "ik", "pole", "target", "tgt", "ctrl", "control", "helper", "mch", "socket",
    "attach", "weapon", "prop", "aux", "corrective", "share", "tweak",
}
_ENDS = {"end", "nub", "tip", "top", "site"}
_IGNORED = {"bend", "fk", "bone", "jnt", "def"}
_TORSO_WORDS = {
    "pelvis": ("hips",), "hips": ("hips",), "hip": ("hips",), "root": ("hips",),
    "spine": ("spine", "chest"), "back": ("spine", "chest"), "lowerback": ("spine",),
    "upperback": ("spine", "chest"), "abdomen": ("spine",), "abs": ("spine",),
    "waist": ("spine",), "belly": ("spine",), "torso": ("spine", "chest"),
    "pelvislowerback": ("spine",), "chest": ("chest", "spine"), "upperchest": ("chest",),
    "thorax": ("chest", "spine"), "ribcage": ("chest",), "neck": ("neck",),
    "lowerneck": ("neck",), "upperneck": ("neck",), "head": ("head",), "headtop": ("head_end",),
}
_LIMB_WORDS = {
    "hipjoint": ("hip",), "hip": ("upper_leg", "hip"), "pelvis": ("hip",),
    "thigh": ("upper_leg",), "upleg": ("upper_leg",), "upperleg": ("upper_leg",),
    "femur": ("upper_leg",), "leg": ("lower_leg", "upper_leg"), "calf": ("lower_leg",),
    "shin": ("lower_leg",), "knee": ("lower_leg",), "lowerleg": ("lower_leg",),
    "loleg": ("lower_leg",), "tibia": ("lower_leg",), "foot": ("foot",), "ankle": ("foot",),
    "toe": ("toes",), "toes": ("toes",), "toebase": ("toes",), "ball": ("toes",),
    "metatarsals": ("toes",), "clavicle": ("shoulder",), "clav": ("shoulder",),
    "collar": ("shoulder",), "collarbone": ("shoulder",), "scapula": ("shoulder",),
    "shoulder": ("shoulder", "upper_arm"), "upperarm": ("upper_arm",), "uparm": ("upper_arm",),
    "humerus": ("upper_arm",), "shldr": ("upper_arm",), "arm": ("upper_arm",),
    "forearm": ("lower_arm",), "lowerarm": ("lower_arm",), "loarm": ("lower_arm",),
    "elbow": ("lower_arm",), "radius": ("lower_arm",), "ulna": ("lower_arm",),
    "hand": ("hand",), "wrist": ("hand",), "thumb": ("thumb",), "finger": ("finger",),
    "fingers": ("finger",), "fingerbase": ("finger",), "index": ("finger",),
    "middle": ("finger",), "mid": ("finger",), "ring": ("finger",), "pinky": ("finger",),
    "little": ("finger",), "carpal": ("finger",), "metacarpal": ("finger",), "palm": ("finger",),
}
_KNOWN_WORDS = set(_TORSO_WORDS) | set(_LIMB_WORDS)
# Words that name a digit even inside a longer name ("LeftHandIndex1" is a finger).
_DIGIT_ROLES = ("thumb", "finger", "toes")
# An end-site word turns a role into the role of what lies beyond it.
_BEYOND = {"head": "head_end", "toes": "toes_end", "foot": "toes_end", "hand": "finger",
           "finger": "finger", "thumb": "thumb"}


def name_tokens(bone_name: str) -> list[str]:
    """A bone name -> lowercase word tokens, namespaces (``mixamorig:``, ``Armature|``)
    and rig prefixes (``DEF-``, ``Bip01``) dropped: ``"mixamorig:LeftUpLeg"`` ->
    ``["left", "up", "leg"]``."""
    name = re.split(r"[:|]", bone_name)[-1]
    tokens = [t.lower() for chunk in re.split(r"[\s._\-]+", name) for t in _TOKEN.findall(chunk)]
    while len(tokens) > 1 and (tokens[0] in _PREFIXES or tokens[0].isdigit()):
        tokens = tokens[1:]
    return tokens


def _split_side(tokens: list[str]) -> tuple[str, list[str]]:
    """The side a name gives and the tokens without it: a side word anywhere, else an
    ``l``/``r``/``left``/``right`` glued to the front of a known word (``lfemur``)."""
    for i, token in enumerate(tokens):
        if token in _SIDE_WORDS:
            return _SIDE_WORDS[token], tokens[:i] + tokens[i + 1 :]
    for i, token in enumerate(tokens):
        if token in _KNOWN_WORDS:
            continue
        for prefix in ("left", "right", "l", "r"):
            rest = token[len(prefix) :]
            if token.startswith(prefix) and rest in _KNOWN_WORDS:
                return _SIDE_WORDS[prefix], tokens[:i] + [rest] + tokens[i + 1 :]
    return "", tokens


def name_key(bone_name: str) -> tuple[str, str]:
    """A bone name -> (side, the other words run together), equal for spellings of one
    name: ``"mixamorig1:LeftUpLeg"``, ``"upleg.L"`` and ``"Left_Up_Leg"`` all give
    ``("left", "upleg")``."""
    side, tokens = _split_side(name_tokens(bone_name))
    return side, "".join(tokens)


@functools.lru_cache(maxsize=4096)
def read_bone_name(bone_name: str) -> NameReading:
    """What ``bone_name`` says about the body part it moves (see the module doc):
    ``"Bip01 L Thigh"`` -> ``("left", ("upper_leg",))``, ``"lShldrBend"`` ->
    ``("left", ("upper_arm",))``, ``"upperarm_twist_01_l"`` -> ``("left", ())``."""
    side, tokens = _split_side(name_tokens(bone_name))
    if any(t in _HELPERS for t in tokens):
        return NameReading(side, ())
    end = any(t in _ENDS for t in tokens)
    words = []
    for i, token in enumerate(tokens):
        if token == "finger" and i + 1 < len(tokens) and tokens[i + 1].startswith("0"):
            words.append("thumb")  # Biped: Finger0, Finger01, Finger02 are the thumb
        elif not (token.isdigit() or token in _ENDS or token in _IGNORED):
            words.append(token)
    table = _LIMB_WORDS if side else _TORSO_WORDS
    matches = []
    for start in range(len(words)):
        for stop in range(start + 1, min(start + 3, len(words)) + 1):
            word = "".join(words[start:stop])
            if word in table:
                roles = table[word]
                matches.append((roles[0] in _DIGIT_ROLES, len(word), roles))
    if not matches:
        return NameReading(side, ())
    roles = max(matches, key=lambda m: m[:2])[2]
    if end:
        roles = tuple(dict.fromkeys(_BEYOND[r] for r in roles if r in _BEYOND))
    return NameReading(side, roles)


# ---- the rig ------------------------------------------------------------------------
@dataclass(frozen=True)
class RigBones:
    """A rig's bones in its rest pose, in armature space.

    ``parents`` (B,): each bone's parent index, -1 for none; ``heads``, ``tails``
    (B, 3). ``up`` and ``forward`` (3,): the world's up and the usual facing of a
    character (Blender: world -Y) in armature space, used only where the geometry
    does not tell which way the character faces.
    """

    names: tuple[str, ...]
    parents: np.ndarray
    heads: np.ndarray
    tails: np.ndarray
    up: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    forward: np.ndarray = field(default_factory=lambda: np.array([0.0, -1.0, 0.0]))

    def __post_init__(self):
        count = len(self.names)
        parents = np.asarray(self.parents, dtype=int)
        shapes = (parents.shape, np.shape(self.heads), np.shape(self.tails))
        if shapes != ((count,), (count, 3), (count, 3)):
            raise ValueError(f"RigBones needs one parent, head and tail per bone; got {shapes}")
        if np.any((parents < -1) | (parents >= count)):
            raise ValueError("a bone's parent index is out of range")
        object.__setattr__(self, "parents", parents)
        for name in ("heads", "tails", "up", "forward"):
            object.__setattr__(self, name, np.asarray(getattr(self, name), dtype=np.float64))


class _Tree:
    """Hierarchy and rest-pose geometry: children, the longest path below each bone
    (``reach``: from its head to the farthest tip) and the child that path takes."""

    def __init__(self, bones: RigBones):
        self.names, self.parents = bones.names, bones.parents
        self.children: list[list[int]] = [[] for _ in bones.names]
        for bone, parent in enumerate(self.parents):
            if parent >= 0:
                self.children[parent].append(bone)
        self.heads = bones.heads
        # Head to head from each bone's parent (0 for roots).
        offset = np.linalg.norm(self.heads - self.heads[np.maximum(self.parents, 0)], axis=1)
        # Only a leaf's tail says where a chain ends (a bone with children reaches as
        # far as they do), and formats without tails (glTF) import them at any length:
        # a leaf reaches at most twice its parent's segment.
        vectors = bones.tails - bones.heads
        length = np.linalg.norm(vectors, axis=1)
        leaf = np.array([not c for c in self.children])
        limit = np.where(leaf & (offset > 0), 2.0 * offset, np.inf)
        scale = np.minimum(1.0, limit / np.maximum(length, 1e-12))
        self.tails = self.heads + vectors * scale[:, None]
        self.reach = np.where(leaf, np.linalg.norm(self.tails - self.heads, axis=1), 0.0)
        self.main_child = np.full(len(bones.names), -1)
        for bone in reversed(bone_order(self.parents)):
            if self.children[bone]:
                through = [offset[c] + self.reach[c] for c in self.children[bone]]
                self.main_child[bone] = self.children[bone][int(np.argmax(through))]
                self.reach[bone] = max(self.reach[bone], max(through))
        self.size = float(self.reach.max(initial=0.0))  # the rig's longest path

    def line(self, bone: int) -> list[int]:
        """``bone`` and the children the longest path below it goes through."""
        line = [bone]
        while self.main_child[line[-1]] >= 0:
            line.append(int(self.main_child[line[-1]]))
        return line

    def points(self, line: list[int]) -> np.ndarray:
        """The joints along a line: its bones' heads, then the last tail. -> (len + 1, 3)"""
        return np.vstack([self.heads[line], self.tails[line[-1]]])

    def ancestors(self, bone: int) -> list[int]:
        """Parent, grandparent, ... of ``bone``."""
        return ancestors(self.parents, bone)

    def span(self, line: list[int]) -> tuple[int, float]:
        """How many real segments (over 2 % of the rig) a line has, and the length of
        its first three: a limb's shoulder or hip, upper and lower part."""
        segments = np.linalg.norm(np.diff(self.points(line), axis=0), axis=1)
        real = segments[segments > 0.02 * self.size]
        return len(real), float(real[:3].sum())


def _unit(vector: np.ndarray) -> np.ndarray:
    return vector / max(float(np.linalg.norm(vector)), 1e-12)


# ---- structure: the torso -----------------------------------------------------------
@dataclass(frozen=True)
class _Pair:
    bone: int  # the bone both limbs hang from
    limbs: tuple[int, int]  # their first bones
    span: float  # both limbs' spans together


_LIMB_SHARE = 0.12  # a limb spans at least this share of the rig's longest path


def _limb_pairs(tree: _Tree, named_ends: set[int]) -> list[_Pair]:
    """Two children of one bone that both start a limb, of about the same span; a chain
    that reaches a bone of ``named_ends`` (feet and hands by name) needs only two
    segments."""
    pairs = []
    for bone, children in enumerate(tree.children):
        limbs = []
        for child in children:
            if tree.reach[child] < _LIMB_SHARE * tree.size:  # a span never exceeds the reach
                continue
            line = tree.line(child)
            count, span = tree.span(line)
            needed = 2 if named_ends.intersection(line) else 3
            if count >= needed and span >= _LIMB_SHARE * tree.size:
                limbs.append((child, span))
        for i, (a, span_a) in enumerate(limbs):
            for b, span_b in limbs[i + 1 :]:
                if max(span_a, span_b) <= 1.3 * min(span_a, span_b):
                    pairs.append(_Pair(bone, (a, b), span_a + span_b))
    return pairs


@dataclass(frozen=True)
class _Torso:
    hips: int  # the common ancestor of the pelvis (legs' bone) and the chest (arms' bone)
    legs: _Pair
    arms: _Pair
    up: np.ndarray  # (3,) from the legs' roots towards the arms' roots


def _torso_up(tree: _Tree, legs: _Pair, arms: _Pair) -> np.ndarray:
    return _unit(tree.heads[list(arms.limbs)].mean(0) - tree.heads[list(legs.limbs)].mean(0))


def _torso_problem(tree: _Tree, legs: _Pair, arms: _Pair) -> tuple[int, str] | None:
    """Why ``legs`` and ``arms`` cannot be one humanoid's, ranked by how far the check
    got (the furthest explains a refusal best); None when they can."""
    names = tree.names
    pelvis, chest = legs.bone, arms.bone
    above_chest, above_pelvis = [chest, *tree.ancestors(chest)], [pelvis, *tree.ancestors(pelvis)]
    crossed = any(limb in above_chest for limb in legs.limbs) or any(
        limb in above_pelvis for limb in arms.limbs
    )
    if chest in above_pelvis or crossed:
        return 0, f"the limbs under {names[chest]} do not sit above those under {names[pelvis]}"
    if not set(above_chest) & set(above_pelvis):
        return 0, f"{names[chest]} and {names[pelvis]} are in separate hierarchies"
    if not [c for c in tree.children[chest] if c not in arms.limbs]:
        return 1, f"no neck or head branches from {names[chest]} beside its two limbs"
    up = _torso_up(tree, legs, arms)
    for limb in legs.limbs:
        points = tree.points(tree.line(limb))
        if -_unit(points[-1] - points[0]) @ up < np.cos(np.radians(50)):
            return 2, (
                f"the limbs under {names[pelvis]} do not hang down from the spine that joins "
                f"them to those under {names[chest]} (a horizontal torso: a quadruped?)"
            )
    return None


def _find_torso(tree: _Tree, named_ends: set[int]) -> _Torso:
    """The leg pair and the arm pair that fit together best (the longest limbs)."""
    pairs = _limb_pairs(tree, named_ends)
    if len(pairs) < 2:
        found = "no pair of limbs" if not pairs else (
            "only one pair of limbs (" + ", ".join(tree.names[b] for b in pairs[0].limbs) + ")"
        )
        raise NotHumanoidError(
            f"not a humanoid: found {found}; a humanoid has two legs branching from the pelvis "
            "and two arms from the chest, each a chain of three bones or more"
        )
    fits, problems = [], []
    for legs in pairs:
        for arms in pairs:
            problem = _torso_problem(tree, legs, arms)
            if problem is None:
                fits.append((legs.span + arms.span, legs, arms))
            else:
                problems.append(problem)
    if not fits:
        raise NotHumanoidError(f"not a humanoid: {max(problems)[1]}")
    _, legs, arms = max(fits, key=lambda fit: fit[0])
    above_pelvis = [legs.bone, *tree.ancestors(legs.bone)]
    hips = next(b for b in [arms.bone, *tree.ancestors(arms.bone)] if b in above_pelvis)
    return _Torso(hips, legs, arms, _torso_up(tree, legs, arms))


# ---- structure: limbs ----------------------------------------------------------------
Roles = dict[str, tuple[int, ...]]  # role -> bone indices, root to tip
# A detached end (by name) -> what the bone it ends may be called.
_END_OF = {"foot": "lower_leg", "hand": "lower_arm"}


def _limb_end(bones: RigBones, bone: int) -> np.ndarray:
    """Where a childless limb bone ends: its tail, or where a bone as long as its parent's
    segment, continuing it, would end (imports without tails give bones any length)."""
    head = bones.heads[bone]
    own = bones.tails[bone] - head
    segment = head - bones.heads[bones.parents[bone]]
    return head + (own if np.linalg.norm(own) >= 0.5 * np.linalg.norm(segment) else segment)


def _reattach_ends(bones: RigBones, readings, ends: set[int], notes: list[str]) -> RigBones:
    """The rig with each detached foot or hand as the child of the limb it ends (see the
    module doc): a sided bone of ``ends`` (named ``foot`` or ``hand``) with no ancestor
    named for a limb goes under the childless bone, named for no other part nor the other
    side, whose end (:func:`_limb_end`) lies nearest its head, within half its length."""
    parents = bones.parents.copy()
    has_children = np.zeros(len(parents), bool)
    has_children[parents[parents >= 0]] = True

    def named_limb(bone: int) -> bool:
        return bool(readings[bone].side and readings[bone].roles)

    for end in sorted(ends):
        reading = readings[end]
        if not reading.side:
            continue
        if any(named_limb(b) for b in ancestors(parents, end)):
            continue
        wanted = _END_OF[reading.roles[0]]
        candidates = []
        for bone in np.flatnonzero(~has_children & (bones.parents >= 0)):
            other = readings[bone]
            if bone == end or other.side not in ("", reading.side):
                continue
            if other.roles and wanted not in other.roles:
                continue
            target = _limb_end(bones, bone)
            length = np.linalg.norm(target - bones.heads[bone])
            miss = np.linalg.norm(bones.heads[end] - target)
            if miss <= 0.5 * length:
                candidates.append((miss / length, int(bone)))
        if candidates:
            limb = min(candidates)[1]
            parents[end], has_children[limb] = limb, True
            held = bones.names[bones.parents[end]] if bones.parents[end] >= 0 else "nothing"
            notes.append(f"{bones.names[end]} ends {bones.names[limb]}'s limb, by its name "
                         f"and where it lies (the rig parents it to {held})")
    if np.array_equal(parents, bones.parents):
        return bones
    return RigBones(bones.names, parents, bones.heads, bones.tails, bones.up, bones.forward)


@dataclass(frozen=True)
class _Leg:
    line: list[int]
    roles: Roles
    ankle: int | None  # index into line
    foot_vector: np.ndarray  # (3,) ankle to the tip of the toes
    knee_offset: np.ndarray  # (3,) the knee off the hip-ankle line


def _distances(points: np.ndarray) -> np.ndarray:
    """Every point's distance to every other. (N, 3) -> (N, N)"""
    return np.linalg.norm(points[:, None] - points[None], axis=-1)


def _first_best(cost: np.ndarray) -> tuple[int, ...]:
    """The index of the smallest cost, the earliest (in C order) among equal ones."""
    return np.unravel_index(int(np.argmin(np.round(cost, 9))), cost.shape)


def _most_even_split(points: np.ndarray, stop: int) -> tuple[int, int]:
    """(a, b), a < b < stop, for which a -> b and b -> stop are most nearly as long."""
    distance = _distances(points)
    b, a = np.meshgrid(np.arange(stop), np.arange(stop), indexing="ij")
    upper, lower = distance[a, b], distance[b, stop]
    valid = (a < b) & (upper > 0) & (lower > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        cost = np.where(valid, np.abs(np.log(upper / lower)), np.inf)
    b, a = _first_best(cost)
    return int(a), int(b)


def _segment_leg(tree: _Tree, first: int, up: np.ndarray) -> _Leg:
    line = tree.line(first)
    points = tree.points(line)
    drop = (points[0] - points) @ up
    reached = [k for k in range(2, len(line)) if drop[k] >= 0.75 * drop.max()]
    ankle = reached[0] if reached else None
    stop = len(line) if ankle is None else ankle
    a, b = _most_even_split(points, stop)
    roles = {"upper_leg": (line[a],), "lower_leg": (line[b],)}
    if a > 0:
        roles["hip"] = (line[0],)
    foot_vector = np.zeros(3)
    if ankle is not None:
        for role, k in (("foot", ankle), ("toes", ankle + 1), ("toes_end", ankle + 2)):
            if k < len(line):
                roles[role] = (line[k],)
        foot_vector = points[-1] - points[ankle]
    axis = _unit(points[stop] - points[a])
    knee = points[b] - points[a]
    return _Leg(line, roles, ankle, foot_vector, knee - (knee @ axis) * axis)


def _segment_arm(
    tree: _Tree, first: int, forward: np.ndarray, named_thumbs: set[int], end_sites: bool,
    readings,
) -> tuple[Roles, bool]:
    """Shoulder, upper arm, forearm, hand and digits of the arm that starts at ``first``,
    and whether a thumb name overruled the thumb's direction.

    The wrist is where the fingers branch (a forearm never passes a branch), else
    where the halves from the shoulder are most even and the rest (the hand) is
    shorter than the forearm; the last bone is no hand if the rig ends its chains
    with end-site bones. Where bones of the arm are named for the upper arm or forearm,
    a split that gives those roles to other bones costs more."""
    line = tree.line(first)
    points = tree.points(line)
    distance = _distances(points)
    lengths = np.diagonal(distance, 1)
    beyond = np.maximum(np.cumsum(lengths[::-1])[::-1], 1e-12)  # from each joint to the tip
    branches = np.array([len(tree.children[b]) >= 2 for b in line], dtype=float)
    passed_before = np.concatenate([[0.0], np.cumsum(branches)])  # branches before each joint
    last = len(line) - 1 if end_sites else len(line)
    c, b, a = np.meshgrid(*[np.arange(len(line))] * 3, indexing="ij")
    upper, lower = distance[a, b], distance[b, c]
    valid = (a < b) & (b < c) & (c >= 2) & (c < last) & (upper > 0) & (lower > 0)
    # Names settle splits the lengths leave open (a shoulder as long as the hand).
    unnamed = {}
    for role in ("upper_arm", "lower_arm"):
        named = np.array([readings[bone].roles[:1] == (role,) for bone in line])
        unnamed[role] = ~named if named.any() else np.zeros(len(line), bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        cost = np.abs(np.log(upper / lower)) - 0.3 * branches[c]
        cost += 0.5 * (passed_before[c] - passed_before[b + 1])
        cost += np.maximum(0.0, np.log(beyond[c] / lower))
        cost += 0.5 * (unnamed["upper_arm"][a] + unnamed["lower_arm"][b])
    cost = np.where(valid, cost, np.inf)
    if not np.isfinite(cost).any():
        return {}, False
    a, b, c = (int(k) for k in _first_best(cost)[::-1])
    roles = {"upper_arm": (line[a],), "lower_arm": (line[b],), "hand": (line[c],)}
    if a > 0:
        roles["shoulder"] = (line[0],)
    forearm = float(np.linalg.norm(points[c] - points[b]))
    digits, overruled = _hand_digits(tree, line[c], forearm, forward, named_thumbs)
    return roles | digits, overruled


def _hand_digits(
    tree: _Tree, hand: int, forearm: float, forward: np.ndarray, named_thumbs: set[int]
) -> tuple[Roles, bool]:
    """The thumb (the digit pointing clearly most forward, or the one named so) and the
    longest other digit, its bone at the wrist (a palm bone) apart as ``finger_base``."""
    wrist = tree.heads[hand]
    digits = {}  # first bone -> how much its tip points forward
    for child in tree.children[hand]:
        tip = tree.points(tree.line(child))[-1] - wrist
        if 0 < np.linalg.norm(tip) <= 1.5 * forearm:  # longer: a prop, not a digit
            digits[child] = float(_unit(tip) @ forward)
    if not digits:
        return {}, False
    ahead = sorted(digits, key=digits.get, reverse=True)
    lead = digits[ahead[0]]
    clear = lead > 0.6 if len(ahead) == 1 else lead > 0.3 and lead - digits[ahead[1]] > 0.2
    by_direction = ahead[0] if clear else None
    named = [c for c in digits if c in named_thumbs]
    thumb = named[0] if len(named) == 1 else by_direction
    roles: Roles = {}
    if thumb is not None:
        roles["thumb"] = tuple(tree.line(thumb))
    others = [c for c in digits if c != thumb]
    if others:
        line = tree.line(
            max(others, key=lambda c: np.linalg.norm(tree.heads[c] - wrist) + tree.reach[c])
        )
        if len(line) > 1 and np.linalg.norm(tree.heads[line[0]] - wrist) < 0.15 * forearm:
            roles["finger_base"], line = (line[0],), line[1:]
        roles["finger"] = tuple(line)
    return roles, thumb != by_direction


# ---- structure: spine, neck and head ----------------------------------------------------
def _torso_roles(tree: _Tree, torso: _Torso, end_sites: bool) -> Roles:
    """Hips, spine (the bones from the hips to the chest), chest, and on the branch rising
    most from the chest the neck bones, head and head end: the head is the first bone
    that branches (face bones), else the top of the chain, or the one below it when the
    rig ends its chains with end-site bones (its toes do)."""
    chest, up = torso.arms.bone, torso.up
    branches = [c for c in tree.children[chest] if c not in torso.arms.limbs]
    line = [max(branches, key=lambda c: (tree.points(tree.line(c))[-1] @ up))]
    while len(tree.children[line[-1]]) == 1:
        line.append(tree.children[line[-1]][0])
    roles: Roles = {}
    if tree.children[line[-1]]:  # the face branches off the head
        head, neck = line[-1], line[:-1]
        rising = [
            c for c in tree.children[head]
            if not tree.children[c] and (tree.heads[c] - tree.heads[head]) @ up > 0
        ]
        if end_sites and rising:
            roles["head_end"] = (max(rising, key=lambda c: tree.heads[c] @ up),)
    elif end_sites and len(line) >= 2:
        head, neck = line[-2], line[:-2]
        roles["head_end"] = (line[-1],)
    else:
        head, neck = line[-1], line[:-1]
    roles["head"] = (head,)
    between = tree.ancestors(chest)
    roles |= {"hips": (torso.hips,), "chest": (chest,), "neck": tuple(neck)}
    roles["spine"] = tuple(reversed(between[: between.index(torso.hips)]))
    return roles


def _axial_by_names(tree: _Tree, axial: Roles, readings, notes: list[str]) -> set[str]:
    """Move hips, chest and head to bones the names clearly call so, where the structure
    allows (the hips above the legs' bone, the chest below the arms' bone when that one
    is named a neck, the head along the neck); returns the roles the names moved."""
    names, moved = tree.names, set()

    def says(bone: int, role: str) -> bool:
        reading = readings[bone]
        return not reading.side and reading.roles[:1] == (role,)

    hips, chest = axial["hips"][0], axial["chest"][0]
    spine_length = np.linalg.norm(tree.heads[chest] - tree.heads[hips])
    above = tree.ancestors(hips)
    near = np.linalg.norm(tree.heads[above] - tree.heads[hips], axis=1) <= 0.35 * spine_length
    named_hips = [k for k, b in enumerate(above) if says(b, "hips") and near[k]]
    if not says(hips, "hips") and named_hips:
        k = named_hips[0]
        axial["spine"] = (*reversed(above[:k]), hips, *axial["spine"])
        axial["hips"] = (above[k],)
        moved |= {"hips", "spine"}
        notes.append(f"hips: {names[above[k]]}, by its name, above the legs' {names[hips]}")
    if says(chest, "neck") and axial["spine"]:
        axial["neck"] = (chest, *axial["neck"])
        axial["chest"], axial["spine"] = axial["spine"][-1:], axial["spine"][:-1]
        moved |= {"chest", "neck", "spine"}
        notes.append(f"chest: {names[axial['chest'][0]]}; the arms hang off the neck")
    upper = [*axial["neck"], *axial["head"], *axial.get("head_end", ())]
    heads = [b for b in upper if says(b, "head")]
    if heads and heads[0] != axial["head"][0]:
        k = upper.index(heads[0])
        axial["neck"], axial["head"], axial["head_end"] = (
            tuple(upper[:k]), (upper[k],), tuple(upper[k + 1 : k + 2])
        )
        moved |= {"head", "neck", "head_end"}
    necks = [k for k, b in enumerate(axial["neck"]) if says(b, "neck")]
    if necks and necks[0] > 0:  # chest bones between the arms' bone and the neck
        axial["neck"] = axial["neck"][necks[0] :]
        moved.add("neck")
    return moved


# ---- sides and facing -------------------------------------------------------------------
def _facing(legs: list[_Leg], tree: _Tree, bones: RigBones, up: np.ndarray) -> tuple:
    """Which way the character faces (a unit vector perpendicular to ``up``) and a note
    on what told."""

    def flat(vector):
        return vector - (vector @ up) * up

    feet = flat(sum(leg.foot_vector for leg in legs))
    foot_length = np.mean([np.linalg.norm(leg.foot_vector) for leg in legs])
    if foot_length > 0 and np.linalg.norm(feet) > 0.2 * foot_length:
        return _unit(feet), "facing from the toes"
    knees = flat(sum(leg.knee_offset for leg in legs))
    if np.linalg.norm(knees) > 0.02 * np.mean([tree.reach[leg.line[0]] for leg in legs]):
        return _unit(knees), "facing from the knees"
    # The usual facing, or for a character lying along it, the world's up (the two are
    # perpendicular, so one of them is far from the torso's axis).
    hints = ((flat(bones.forward), "world -Y"), (flat(bones.up), "world up"))
    direction, told = max(hints, key=lambda hint: np.linalg.norm(hint[0]))
    return _unit(direction), f"facing assumed: {told} (the feet and knees do not tell)"


def _side_by_names(tree: _Tree, limb: int, readings) -> str:
    """The side most of a limb's bones are named for ("" for none or a tie)."""
    votes = Counter(readings[b].side for b in tree.line(limb) if readings[b].side).most_common()
    return votes[0][0] if votes and (len(votes) == 1 or votes[1][1] < votes[0][1]) else ""


def _sides(tree: _Tree, pair: _Pair, left: np.ndarray, readings, what: str, notes: list[str]):
    """The sides of a pair's limbs (in ``pair.limbs`` order) and how they were told: by
    where the limbs lie, by their names, or both. -> ((side, side), level)"""
    lateral = [tree.points(tree.line(limb)).mean(0) @ left for limb in pair.limbs]
    by_geometry = None
    if abs(lateral[0] - lateral[1]) > 0.05 * pair.span:
        by_geometry = ("left", "right") if lateral[0] > lateral[1] else ("right", "left")
    by_names = tuple(_side_by_names(tree, limb, readings) for limb in pair.limbs)
    if set(by_names) == set(SIDES):
        if by_geometry == by_names:
            return by_names, AGREE
        if by_geometry is not None:
            notes.append(f"the bone names put the {what} on the other sides; names followed")
        return by_names, NAMES
    if by_geometry is not None:
        return by_geometry, STRUCTURE
    notes.append(
        f"the {what} coincide in the rest pose: their sides are a guess (name the bones "
        "with their sides, or set them by hand)"
    )
    return ("left", "right"), GUESS


# ---- names and structure together ---------------------------------------------------
@dataclass(frozen=True)
class JointMapping:
    """One skeleton's canonical joints -> bones, each with how it was decided."""

    skeleton: str
    joints: dict[str, str]
    levels: dict[str, str]
    notes: tuple[str, ...] = ()


@dataclass(frozen=True)
class Humanoid:
    """A rig's body roles -> bone names (root to tip), each with how it was decided.

    Roles: ``hips``, ``spine`` (every bone between hips and chest), ``chest``,
    ``neck`` (every bone), ``head``, ``head_end`` and, after ``left.`` or
    ``right.``: ``hip`` (a hip-joint bone), ``upper_leg``, ``lower_leg``,
    ``foot``, ``toes``, ``toes_end``, ``shoulder``, ``upper_arm``,
    ``lower_arm``, ``hand``, ``thumb``, ``finger_base`` (a palm bone) and
    ``finger`` (the longest finger, knuckle to tip).
    """

    roles: dict[str, tuple[str, ...]]
    levels: dict[str, str]
    notes: tuple[str, ...]

    def joints(self, skeleton: str) -> JointMapping:
        """The canonical joints of ``skeleton`` ("h36m" or "cmu") that get a bone."""
        joints, levels = {}, {}
        for joint, role, pick in CANONICAL_ROLES[skeleton]:
            bone = _PICKS[pick](self.roles.get(role, ()))
            if bone is not None:
                joints[joint], levels[joint] = bone, self.levels[role]
        return JointMapping(skeleton, joints, levels, self.notes)


def detect_humanoid(bones: RigBones) -> Humanoid:
    """A rig's bones -> humanoid roles (see the module doc). Raises
    :class:`NotHumanoidError` for a rig that is not a humanoid."""
    readings = [read_bone_name(name) for name in bones.names]
    named_ends = {b for b, reading in enumerate(readings) if reading.roles[:1] in (
        (role,) for role in _END_OF)}
    reattached: list[str] = []
    tree = _Tree(_reattach_ends(bones, readings, named_ends, reattached))
    torso = _find_torso(tree, named_ends)
    legs = [_segment_leg(tree, limb, torso.up) for limb in torso.legs.limbs]
    forward, facing = _facing(legs, tree, bones, torso.up)
    left = np.cross(torso.up, forward)
    notes = [facing, *reattached]
    roles: Roles = {}
    levels: dict[str, str] = {}
    named_thumbs = {b for b, reading in enumerate(readings) if "thumb" in reading.roles}

    def record(side: str, side_level: str, limb: Roles, thumb_by_name: bool = False) -> None:
        """A limb's roles; each one's level: the side's unless names and structure agreed
        on the side, then whether the bones' names agree with the role too."""
        for role, chain in limb.items():
            key = f"{side}.{role}"
            roles[key] = chain
            word = "finger" if role == "finger_base" else role
            named = all(word in readings[b].roles and readings[b].side == side for b in chain)
            if side_level == GUESS:
                levels[key] = GUESS
            elif side_level == NAMES or (role == "thumb" and thumb_by_name):
                levels[key] = NAMES
            else:
                levels[key] = AGREE if named and side_level == AGREE else STRUCTURE

    leg_sides, leg_level = _sides(tree, torso.legs, left, readings, "legs", notes)
    for leg, side in zip(legs, leg_sides, strict=True):
        record(side, leg_level, leg.roles)
    end_sites = all(leg.ankle is not None and len(leg.line) - leg.ankle >= 3 for leg in legs)
    arm_sides, arm_level = _sides(tree, torso.arms, left, readings, "arms", notes)
    for limb, side in zip(torso.arms.limbs, arm_sides, strict=True):
        record(side, arm_level, *_segment_arm(tree, limb, forward, named_thumbs, end_sites,
                                                 readings))
    axial = _torso_roles(tree, torso, end_sites)
    by_names = _axial_by_names(tree, axial, readings, notes)
    for role, chain in axial.items():
        if chain:
            roles[role] = chain
            named = all(role in readings[b].roles and not readings[b].side for b in chain)
            levels[role] = NAMES if role in by_names else AGREE if named else STRUCTURE
    return Humanoid(
        {role: tuple(bones.names[b] for b in chain) for role, chain in roles.items()},
        levels,
        tuple(notes),
    )


# ---- canonical joints -------------------------------------------------------------
_PICKS = {
    "first": lambda chain: chain[0] if chain else None,
    "second": lambda chain: chain[1] if len(chain) > 1 else None,
    "first_of_several": lambda chain: chain[0] if len(chain) > 1 else None,
    "middle": lambda chain: chain[len(chain) // 2] if chain else None,
    "middle_of_several": lambda chain: chain[len(chain) // 2] if len(chain) > 1 else None,
}


def _limb_rows(skeleton: str, side: str) -> list[tuple[str, str, str]]:
    word, letter = side.capitalize(), side[0].upper()
    rows = [
        (f"{word}UpLeg", "upper_leg", "first"), (f"{word}Leg", "lower_leg", "first"),
        (f"{word}Foot", "foot", "first"), (f"{word}ToeBase", "toes", "first"),
        (f"{word}ToeBase_end", "toes_end", "first"), (f"{word}Shoulder", "shoulder", "first"),
        (f"{word}Arm", "upper_arm", "first"), (f"{word}ForeArm", "lower_arm", "first"),
        (f"{word}Hand", "hand", "first"),
    ]
    if skeleton == "h36m":
        rows += [(f"{word}HandThumb", "thumb", "first"),
                 (f"{word}HandThumb_end", "thumb", "second"),
                 (f"{letter}_Wrist_End", "finger", "first"),
                 (f"{letter}_Wrist_End_end", "finger", "second")]
    else:
        rows += [(f"{letter}HipJoint", "hip", "first"),
                 (f"{word}FingerBase", "finger_base", "first"),
                 (f"{word}HandIndex1", "finger", "first"),
                 (f"{word}HandIndex1_end", "finger", "second"),
                 (f"{letter}Thumb", "thumb", "first"),
                 (f"{letter}Thumb_end", "thumb", "second")]
    return [(joint, f"{side}.{role}", pick) for joint, role, pick in rows]


def _canonical_rows(skeleton: str) -> tuple[tuple[str, str, str], ...]:
    if skeleton == "h36m":
        torso = [("Hips", "hips", "first"), ("Spine", "spine", "first"),
                 ("Spine1", "chest", "first"), ("Neck", "neck", "first"),
                 ("Head", "head", "first"), ("Head_end", "head_end", "first")]
    else:  # CMU: lower back, upper back, thorax; a neck base (zero length), the upper neck
        torso = [("Hips", "hips", "first"), ("LowerBack", "spine", "first"),
                 ("Spine", "spine", "middle_of_several"), ("Spine1", "chest", "first"),
                 ("Neck", "neck", "first_of_several"), ("Neck1", "neck", "middle"),
                 ("Head", "head", "first"), ("Head_end", "head_end", "first")]
    rows = tuple(torso + _limb_rows(skeleton, "left") + _limb_rows(skeleton, "right"))
    assert sorted(j for j, _, _ in rows) == sorted(get_skeleton(skeleton).joint_names), skeleton
    return rows


# Per skeleton: (canonical joint, role, which bone of the role's chain).
CANONICAL_ROLES = {name: _canonical_rows(name) for name in ("h36m", "cmu")}
REQUIRED_ROLES = ("hips", "chest", "head") + tuple(
    f"{side}.{role}"
    for side in SIDES
    for role in ("upper_leg", "lower_leg", "foot", "upper_arm", "lower_arm", "hand")
)
# Joints without which the conversion means little: hips, chest, head and the limbs.
REQUIRED_JOINTS = {
    name: tuple(joint for joint, role, pick in rows if role in REQUIRED_ROLES)
    for name, rows in CANONICAL_ROLES.items()
}


def summarize_levels(levels: dict[str, str], skeleton: str) -> str:
    """How the required joints of ``skeleton`` were decided, in one line:
    ``"16 required joints: 12 names+structure, 4 structure"``."""
    required = REQUIRED_JOINTS[skeleton]
    counts = Counter(levels.get(joint, "unmapped") for joint in required)
    order = [level for level in counts if level not in LEVELS]
    parts = [f"{counts[level]} {level}" for level in (*LEVELS, *order) if counts[level]]
    return f"{len(required)} required joints: {', '.join(parts)}"
