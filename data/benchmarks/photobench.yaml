# PhotoBench-Sim (photoagent bench --suite photobench): the missions are drawn from these
# definitions by photoagent/bench/missions.py. Mission i uses numpy's
# default_rng([seed, i]), so a mission is the same on every machine and every run.
#
# A mission is a scene family (a scene file of data/scenes) with its layout redrawn across
# its support, a category's change to it (clutter, an occluder, a wall or a table edge),
# and one meaning said in one of its phrasings. The meaning's checks are the success test,
# judged on the ground truth by photoagent/sim/evaluate.py (`check`): [kind, A(, B or a
# region)], where A, B, C are the objects the instruction names.
#
# The phrasings are written as people ask for photos, several a meaning; they are not
# taken from the planner's lexicon (photoagent/reasoning/lexicon.py), and a phrasing the
# planner does not understand is a failure it earns.
seed: 0        # the development split; --seed 1 draws the test split (report only)
missions: 200
# The meanings with an `expect` also take the phrasings of this evaluation set's cases that
# assert their subject and that meaning alone (issue 21). It is the held-out set: the
# parser was never tuned on it.
phrasings_from: instructions_heldout.yaml
smoke: 12   # the missions CI runs (the first ones, every category twice)

# Drawn in turn: mission i has category i mod 6.
categories:
  layout:       # one subject, the family's layout redrawn
    families: [banana, cup_can, teddy_lab, dolls_confrontation, cabin, truck_warehouse,
               robodog_factory]
    meanings: [centre, close-up, full, top-down, high-angle, eye-level, region, front,
               side, behind, dramatic, calm]
  clutter:      # 3 to 10 objects in all
    families: [banana, cup_can, teddy_lab, dolls_confrontation]
    objects: [3, 10]
    meanings: [centre, close-up, full, top-down, region, high-angle]
  occlusion:    # a board between the capture arc and the subject
    families: [banana, cup_can, teddy_lab, truck_warehouse, cabin, girl_portrait]
    occluder: true
    meanings: [centre, close-up, full, region]
  edge:         # the subject at a table's edge, or with a wall just behind it
    families: [banana, cup_can, teddy_lab, dolls_confrontation, truck_warehouse,
               robodog_factory, man_whiteboard]
    edge: true
    meanings: [centre, close-up, full, top-down, eye-level]
  composition:  # two or three named objects
    families: [cup_can, teddy_lab, banana, dolls_confrontation, truck_warehouse,
               robodog_factory]
    objects: [3, 6]
    meanings: [centre-and-place, left-of, group, pair-places]
  person:       # a person, facing a drawn direction
    families: [girl_portrait, girl_reading, man_whiteboard, girl_library]
    meanings: [front, side, behind, close-up, full, intimate, dramatic]

# What a user may ask for, and how the photo is judged. `facing`: only for a subject with
# a front; `objects`: how many objects it names (1 unless said).
meanings:
  centre:
    expect: [{place: center}]
    checks: [[center, A], [full, A]]
    say: ["Center the {A}.", "Put the {A} in the middle of the frame.",
          "I'd like the {A} right in the centre of the picture.",
          "Get a centered shot of the {A}.", "Frame the {A} dead center, please."]
  close-up:
    expect: [{shot: close-up}]
    checks: [[close-up, A], [visible, A]]
    say: ["Give the {A} a close-up shot.", "Get in close on the {A}.",
          "A tight shot of the {A}, please.", "Take a close up of the {A}.",
          "Fill the frame with the {A}."]
  full:
    expect: [{shot: full}]
    checks: [[full, A], [visible, A]]
    say: ["Capture a full shot of the {A}.", "Get the whole {A} in the picture.",
          "Show all of the {A}, nothing cut off.", "I want to see the entire {A}.",
          "Take a full view of the {A}."]
  top-down:
    expect: [{phi: top-down}]
    checks: [[top-down, A], [visible, A]]
    say: ["Take a top-down photo of the {A}.", "Shoot the {A} from directly above.",
          "A bird's-eye view of the {A}, please.", "Photograph the {A} from overhead.",
          "Look straight down at the {A}."]
  high-angle:
    expect: [{phi: high}]
    checks: [[high-angle, A], [visible, A]]
    say: ["Take a high-angle shot of the {A}.", "Photograph the {A} from slightly above.",
          "Look down at the {A} from a high angle."]
  eye-level:
    expect: [{phi: eye-level}]
    checks: [[eye-level, A], [visible, A]]
    say: ["Take an eye-level shot of the {A}.", "Shoot the {A} straight on, at eye level.",
          "Photograph the {A} from its own height, eye level."]
  region:
    checks: [[region, A, R], [full, A]]
    # a whole standing figure placed low in the frame leaves the frame's upper half
    # empty: nobody asks for that photo
    not_for_figures: [lower-left quadrant, lower-right quadrant, bottom third]
    say: ["Put the {A} in the {R}.", "Frame it so the {A} sits in the {R}.",
          "Place the {A} in the {R} of the picture.", "I want the {A} in the {R}."]
  front:
    facing: true
    expect: [{theta: front}]
    checks: [[front, A], [visible, A]]
    say: ["Photograph the {A} from the front.", "Get a front view of the {A}.",
          "Shoot the {A} head-on.", "Take a picture of the {A} facing the camera."]
  side:
    facing: true
    expect: [{theta: profile}]
    checks: [[side, A], [visible, A]]
    say: ["Take a profile shot of the {A}.", "Show the {A} from the side.",
          "Get a side view of the {A}.", "Photograph the {A} side on."]
  behind:
    facing: true
    expect: [{theta: behind}, {theta: back}]
    checks: [[behind, A], [visible, A]]
    say: ["Photograph the {A} from behind.", "Take a rear view of the {A}.",
          "Show me the {A} from the back.", "Get a back view of the {A}."]
  # The moods (mood: true) are judged by their checks but reported as a category of their
  # own, apart from the headline: a feeling has more than one fair reading.
  dramatic:     # drama: a low camera looking up
    mood: true
    checks: [[low-angle, A], [visible, A]]
    say: ["Make the {A} look dramatic.", "Give me a dramatic, heroic shot of the {A}.",
          "Take an epic, powerful photo of the {A}."]
  calm:         # calm: the whole subject, with space around it
    mood: true
    checks: [[full, A], [roomy, A]]
    say: ["A calm, peaceful picture of the {A}.", "Take a serene photo of the {A}.",
          "Something quiet and relaxed of the {A}."]
  intimate:     # intimacy: close, at eye level
    mood: true
    checks: [[close-up, A], [eye-level, A], [visible, A]]
    say: ["Take an intimate portrait of the {A}.", "Something personal and close of the {A}.",
          "A tender, cozy shot of the {A}."]
  centre-and-place:
    objects: 2
    checks: [[center, A], [region, B, R], [full, A], [full, B]]
    say: ["Center the {A} and put the {B} in the {R}.",
          "Keep the {A} in the middle with the {B} in the {R}.",
          "I want the {A} centred and the {B} in the {R}."]
  pair-places:
    objects: 2
    checks: [[region, A, left], [region, B, right], [full, A], [full, B]]
    say: ["Put the {A} on the left and the {B} on the right.",
          "Have the {A} at the left of the picture and the {B} at its right.",
          "Left half: the {A}. Right half: the {B}."]
  left-of:
    objects: 2
    checks: [[left-of, A, B], [full, A], [full, B]]
    say: ["Get the {A} and the {B} in one shot, with the {A} left of the {B}.",
          "Show the {A} to the left of the {B}.",
          "Photograph the {A} beside the {B}, the {A} on the left."]
  group:
    objects: 3
    checks: [[full, A], [full, B], [full, C]]
    say: ["Get the {A}, the {B} and the {C} all in one photo.",
          "A shot with the {A}, the {B} and the {C}, none of them cut off.",
          "Fit the {A}, the {B} and the {C} in the frame together."]

# What kind of thing a subject is. A phrasing taken from the evaluation set keeps the kind
# of the subject it was written about, and is said only of a subject of that kind: a
# portrait of a person is not asked of a block, a number plate not of a teddy bear. A
# figure (a humanoid of the scene) is a person; a name not listed is an object.
kinds:
  person: [person, man, woman, girl, boy, child, baby, toddler, doll, grandma, señora,
           bride, groom, fiancée, couple, crowd, friend, boss, ballerina, barista,
           bartender, boxer, chef, climber, cyclist, fisherman, guitarist, hiker,
           interviewee, nurse, runner, saxophonist, singer, soldier, surfer, scarecrow]
  vehicle: [truck, car, bus, van, jeep, tractor, tram, bicycle, bike, motorbike,
            motorcycle, scooter, sailboat, wheelbarrow]
  animal: [dog, puppy, poodle, cat, horse, goat, donkey, giraffe, ladybug]
  building: [cabin, house, cottage, barn, lighthouse, café, façade, bridge]

# How people name the judge's regions (photoagent/sim/evaluate.py REGIONS), for {R}.
regions:
  upper-left quadrant: [upper left corner, top left, upper-left quadrant]
  upper-right quadrant: [upper right corner, top right, upper-right quadrant]
  lower-left quadrant: [lower left corner, bottom left, lower-left quadrant]
  lower-right quadrant: [lower right corner, bottom right, lower-right quadrant]
  left third: [left third]
  right third: [right third]
  top third: [top third, upper third]
  bottom third: [bottom third, lower third]

# Clutter: kinds of photoagent/sim/synthetic.py's library added to a table, never of a
# label the scene already has (so "the cup" names one object).
clutter: [cup, duck, can, book, block, banana, napkin, ball, toy brick, toy robot, tray]
