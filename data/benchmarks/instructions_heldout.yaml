# Held-out test set for the instruction parser (issue 21), written without reading the parser or the other sets; never used to tune it.
# Each case lists only the slots it asserts; a slot given as null must stay unset.
cases:
  # ---------------------------------------------------------------- shot_size
  - text: "Can you grab a wide establishing shot of the lighthouse, with the whole bay around it?"
    category: shot_size
    expect: {subject: lighthouse, shot: wide}
  - text: "get the whole bicycle in, both wheels just touching the edges of the frame"
    category: shot_size
    expect: {subject: bicycle, shot: full}
  - text: "Waist-up on the groom, please."
    category: shot_size
    expect: {subject: groom, shot: medium}
  - text: "chest up of the chef pls"
    category: shot_size
    expect: {subject: chef, shot: medium close-up}
  - text: "I'd love a full-length portrait of the bride in her gown."
    category: shot_size
    expect: {subject: bride, shot: full}
  - text: "Need a super tight macro of the ladybug, like, just her spots."
    category: shot_size
    expect: {subject: ladybug, shot: extreme close-up}
  - text: "Pull way back so the tractor is just a speck in that big field."
    category: shot_size
    expect: {subject: tractor, shot: wide}
  - text: "MCU on the interviewee, standard talking-head framing."
    category: shot_size
    expect: {subject: interviewee, shot: medium close-up}
  - text: "Please take photo of sofa so it is all inside frame, just fit, not more."
    category: shot_size
    expect: {subject: sofa, shot: full}
  - text: "Medium shot of the bartender, roughly from the waist up."
    category: shot_size
    expect: {subject: bartender, shot: medium}
  - text: "Make the cat look tiny in that huge empty living room."
    category: shot_size
    expect: {subject: cat, shot: wide}
  - text: "Frame the old fisherman so his face fills the whole frame."
    category: shot_size
    expect: {subject: fisherman, shot: close-up}
  - text: "Nice close-up of the croissant, would you?"
    category: shot_size
    expect: {subject: croissant, shot: close-up}

  # ----------------------------------------------------------- vertical_angle
  - text: "Shoot the pizza straight down from above, flat-lay style."
    category: vertical_angle
    expect: {subject: pizza, phi: top-down}
  - text: "Bird's-eye view of the chessboard, directly overhead."
    category: vertical_angle
    expect: {subject: chessboard, phi: top-down}
  - text: "Lie on the ground and shoot straight up at the giraffe."
    category: vertical_angle
    expect: {subject: giraffe, phi: worm}
  - text: "Low-angle shot on the boxer, make him look like a champ."
    category: vertical_angle
    expect: {subject: boxer, phi: low}
  - text: "Crouch down and get the toddler at her own eye level."
    category: vertical_angle
    expect: {subject: toddler, phi: eye-level}
  - text: "From a bit above, looking down at the puppy."
    category: vertical_angle
    expect: {subject: puppy, phi: high}
  - text: "Overhead flat lay of the cutting board, camera pointing straight down."
    category: vertical_angle
    expect: {subject: cutting board, phi: top-down}
  - text: "Worm's-eye view of the oak tree."
    category: vertical_angle
    expect: {subject: oak tree, phi: worm}
  - text: "Hold the camera up high and angle it down on the crowd."
    category: vertical_angle
    expect: {subject: crowd, phi: high}
  - text: "Photograph the dog with the lens level with his nose."
    category: vertical_angle
    expect: {subject: dog, phi: eye-level}
  - text: "Shoot up at the statue from a little below."
    category: vertical_angle
    expect: {subject: statue, phi: low}
  - text: "Look down on the sleeping cat from the top of the stairs."
    category: vertical_angle
    expect: {subject: cat, phi: high}
  - text: "Eye-level shot of the scooter, no tilting up or down."
    category: vertical_angle
    expect: {subject: scooter, phi: eye-level}

  # ---------------------------------------------------------------- direction
  - text: "Photograph the horse from the side."
    category: direction
    expect: {subject: horse, theta: profile}
  - text: "Get the car from behind so the number plate shows."
    category: direction
    expect: {subject: car, theta: back}
  - text: "Shoot the singer head-on."
    category: direction
    expect: {subject: singer, theta: front}
  - text: "Three-quarter view of the teapot, please."
    category: direction
    expect: {subject: teapot, theta: three-quarter}
  - text: "I want the guitarist in profile."
    category: direction
    expect: {subject: guitarist, theta: profile}
  - text: "walk round the back of the motorbike and take it from there"
    category: direction
    expect: {subject: motorbike, theta: back}
  - text: "Shoot the house face-on from the street."
    category: direction
    expect: {subject: house, theta: front}
  - text: "Move over to my left and shoot the lamp from there."
    category: direction
    expect: {subject: lamp, theta: viewer-left}
  - text: "Capture the woman from her right side."
    category: direction
    expect: {subject: woman, theta: subject-right}
  - text: "Shoot the bus from its left-hand side."
    category: direction
    expect: {subject: bus, theta: subject-left}
  - text: "Take the sculpture at a three-quarter angle, not flat-on."
    category: direction
    expect: {subject: sculpture, theta: three-quarter}
  - text: "Go round to the right, as seen from here, and shoot the fountain."
    category: direction
    expect: {subject: fountain, theta: viewer-right}

  # ---------------------------------------------------------------- placement
  - text: "Put the lighthouse on the left third."
    category: placement
    expect: {subject: lighthouse, place: left third}
  - text: "Center the cake in the frame, please."
    category: placement
    expect: {subject: cake, place: center}
  - text: "Keep the surfer in the lower-right part of the picture."
    category: placement
    expect: {subject: surfer, place: lower-right quadrant}
  - text: "Leave plenty of empty space to the right of the cyclist."
    category: placement
    expect: {subject: cyclist, place: left}
  - text: "Frame the moon up in the top-left corner."
    category: placement
    expect: {subject: moon, place: upper-left quadrant}
  - text: "Rule of thirds: put the tree on the right-hand third line."
    category: placement
    expect: {subject: tree, place: right third}
  - text: "Place the bottle at the bottom of the frame."
    category: placement
    expect: {subject: bottle, place: bottom}
  - text: "The dog should be on the left side of the photo."
    category: placement
    expect: {subject: dog, place: left}
  - text: "Put the red balloon in the top-right of the frame."
    category: placement
    expect: {subject: balloon, place: upper-right quadrant}
  - text: "i want the candle right in the middle"
    category: placement
    expect: {subject: candle, place: center}
  - text: "Give the runner room to run into, lots of space on the left."
    category: placement
    expect: {subject: runner, place: right}
  - text: "Put the lemon in the left third of the frame and the lime in the right third."
    category: placement
    expect: {placements: [{object: lemon, place: left third}, {object: lime, place: right third}]}

  # ---------------------------------------------------------------- modifiers
  - text: "Photograph the wide vase."
    category: modifiers
    expect: {subject: vase, shot: null}
  - text: "Take a picture of the low table."
    category: modifiers
    expect: {subject: table, phi: null}
  - text: "Get a nice photo of my close friend."
    category: modifiers
    expect: {subject: friend, shot: null}
  - text: "Shoot the back door."
    category: modifiers
    expect: {theta: null}
  - text: "Take a photo of the high chair."
    category: modifiers
    expect: {phi: null}
  - text: "Photograph the left shoe."
    category: modifiers
    expect: {subject: shoe, place: null, theta: null}
  - text: "Take a picture of the middle child."
    category: modifiers
    expect: {subject: child, place: null}
  - text: "Photograph the long-haired cat."
    category: modifiers
    expect: {subject: cat, shot: null}
  - text: "Snap the wide-angle lens lying on the desk."
    category: modifiers
    expect: {subject: lens, shot: null}
  - text: "Could you photograph the medium pizza?"
    category: modifiers
    expect: {subject: pizza, shot: null}
  - text: "Get a shot of the side table."
    category: modifiers
    expect: {theta: null}
  - text: "Photograph the overhead lamp."
    category: modifiers
    expect: {phi: null}

  # -------------------------------------------------------------------- moods
  - text: "Make the old barn look lonely and forgotten."
    category: moods
    expect: {subject: barn}
  - text: "I want the puppy to look small and vulnerable."
    category: moods
    expect: {subject: puppy}
  - text: "Make the boss look powerful and imposing."
    category: moods
    expect: {subject: boss}
  - text: "Capture how cozy the fireplace feels."
    category: moods
    expect: {subject: fireplace}
  - text: "Give the bouquet a dreamy, romantic vibe."
    category: moods
    expect: {subject: bouquet}
  - text: "Something moody and dramatic with the motorcycle, pls."
    category: moods
    expect: {subject: motorcycle}
  - text: "Make the kitchen feel bright and airy for the listing."
    category: moods
    expect: {subject: kitchen}
  - text: "Get a fun, playful shot of the little girl on the trampoline."
    category: moods
    expect: {subject: girl}
  - text: "Make the wristwatch look luxurious, like a magazine ad."
    category: moods
    expect: {subject: wristwatch}
  - text: "An intimate, up-close portrait of grandma."
    category: moods
    expect: {subject: grandma, shot: close-up}
  - text: "Make the hiker look tiny against the vast, epic mountain."
    category: moods
    expect: {subject: hiker, shot: wide}
  - text: "Shoot the soldier from below so he looks heroic."
    category: moods
    expect: {subject: soldier, phi: low}

  # ------------------------------------------------------------- multi_clause
  - text: "Crouch down to the cat's level and take a close-up of her face."
    category: multi_clause
    expect: {subject: cat, phi: eye-level, shot: close-up}
  - text: "Go around behind the tractor, back up until the whole thing just fits, then shoot."
    category: multi_clause
    expect: {subject: tractor, theta: back, shot: full}
  - text: "Medium shot of the barista from the side, and keep her in the left third."
    category: multi_clause
    expect: {subject: barista, shot: medium, theta: profile, place: left third}
  - text: "First walk to the front of the car, then drop low and shoot up at it."
    category: multi_clause
    expect: {subject: car, theta: front, phi: low}
  - text: "Shoot the pie straight down and put it dead center."
    category: multi_clause
    expect: {subject: pie, phi: top-down, place: center}
  - text: "Put the teddy bear in the bottom-left corner and shoot from slightly above."
    category: multi_clause
    expect: {subject: teddy bear, place: lower-left quadrant, phi: high}
  - text: "Frame the saxophonist waist-up from a low angle, with empty space on the right side of the frame."
    category: multi_clause
    expect: {subject: saxophonist, shot: medium, phi: low, place: left}
  - text: "Stand about two metres from the scarecrow and shoot it in profile."
    category: multi_clause
    expect: {subject: scarecrow, distance_m: 2, theta: profile}
  - text: "Zoom out till the bridge looks small, then tilt so it sits along the bottom of the frame."
    category: multi_clause
    expect: {subject: bridge, shot: wide, place: bottom}
  - text: "Photograph the laptop from the front, at eye level, centred."
    category: multi_clause
    expect: {subject: laptop, theta: front, phi: eye-level, place: center}
  - text: "Get a three-quarter view of the armchair; it should fill about half the frame."
    category: multi_clause
    expect: {subject: armchair, theta: three-quarter, fill: 0.5}
  - text: "Get the ballerina from behind, head to toe, and keep her on the right third."
    category: multi_clause
    expect: {subject: ballerina, theta: back, shot: full, place: right third}

  # ----------------------------------------------------------------- negation
  - text: "Photograph the couch, but not from straight above."
    category: negation
    expect: {subject: couch, not: {phi: top-down}}
  - text: "Don't do a close-up of the baby, I want more of the nursery in it."
    category: negation
    expect: {subject: baby, not: {shot: close-up}}
  - text: "Shoot the donkey, just not from behind."
    category: negation
    expect: {subject: donkey, not: {theta: back}}
  - text: "No low angles on the bride please, it's unflattering."
    category: negation
    expect: {subject: bride, not: {phi: low}}
  - text: "Take the fern, but avoid putting it dead center."
    category: negation
    expect: {subject: fern, not: {place: center}}
  - text: "Photograph the mug, but not a wide shot this time."
    category: negation
    expect: {subject: mug, not: {shot: wide}}
  - text: "Don't shoot the dog in profile, I want to see his face."
    category: negation
    expect: {subject: dog, not: {theta: profile}}
  - text: "Forget the wide shot, get a close-up of the necklace."
    category: negation
    expect: {subject: necklace, shot: close-up, not: {shot: wide}}
  - text: "Shoot the chandelier, but no worm's-eye view."
    category: negation
    expect: {subject: chandelier, not: {phi: worm}}
  - text: "The umbrella shouldn't be on the left of the frame."
    category: negation
    expect: {subject: umbrella, not: {place: left}}
  - text: "Take the sandwich but don't go super close, no extreme close-ups."
    category: negation
    expect: {subject: sandwich, not: {shot: extreme close-up}}
  - text: "I don't want the boy from the front; take him from the side instead."
    category: negation
    expect: {subject: boy, theta: profile, not: {theta: front}}

  # --------------------------------------------------------------- no_meaning
  - text: "asdfgh jkl;"
    category: no_meaning
    expect: {no_meaning: true}
  - text: "hi!"
    category: no_meaning
    expect: {no_meaning: true}
  - text: "Thanks, that's all for now."
    category: no_meaning
    expect: {no_meaning: true}
  - text: "Make it look amazing."
    category: no_meaning
    expect: {no_meaning: true}
  - text: "um... you know what I mean"
    category: no_meaning
    expect: {no_meaning: true}
  - text: "Do your thing."
    category: no_meaning
    expect: {no_meaning: true}
  - text: "What time is it?"
    category: no_meaning
    expect: {no_meaning: true}
  - text: "lol"
    category: no_meaning
    expect: {no_meaning: true}
  - text: "Can you hear me?"
    category: no_meaning
    expect: {no_meaning: true}
  - text: "Add some magic to it."
    category: no_meaning
    expect: {no_meaning: true}
  - text: "Let's see what happens."
    category: no_meaning
    expect: {no_meaning: true}
  - text: "ok ok ok"
    category: no_meaning
    expect: {no_meaning: true}
  - text: "Nice weather today, isn't it?"
    category: no_meaning
    expect: {no_meaning: true}

  # ---------------------------------------------------------------- non_ascii
  - text: "Bitte, a close-up of the dog 🐶"
    category: non_ascii
    expect: {subject: dog, shot: close-up}
  - text: "Take the café from across the street, nice and wide 📸"
    category: non_ascii
    expect: {subject: café, shot: wide}
  - text: "Shoot the crème brûlée from directly above."
    category: non_ascii
    expect: {subject: crème brûlée, phi: top-down}
  - text: "写真お願い — the cat from the side 🐱"
    category: non_ascii
    expect: {subject: cat, theta: profile}
  - text: "Por favor, photo of the piñata from a low angle"
    category: non_ascii
    expect: {subject: piñata, phi: low}
  - text: "can u get the naïve painting straight on 🙏"
    category: non_ascii
    expect: {subject: painting, theta: front}
  - text: "Фото: the bicycle, whole thing in the frame, just fitting"
    category: non_ascii
    expect: {subject: bicycle, shot: full}
  - text: "Put the jalapeño on the right third ✨"
    category: non_ascii
    expect: {subject: jalapeño, place: right third}
  - text: "The fiancée, waist up, s'il vous plaît."
    category: non_ascii
    expect: {subject: fiancée, shot: medium}
  - text: "📷 the lamp → top-left corner"
    category: non_ascii
    expect: {subject: lamp, place: upper-left quadrant}
  - text: "Shoot the façade head-on."
    category: non_ascii
    expect: {subject: façade, theta: front}
  - text: "Take the señora from her left side 😊"
    category: non_ascii
    expect: {subject: señora, theta: subject-left}

  # ------------------------------------------------------------------ numbers
  - text: "Stand 3 metres from the maple and take the picture."
    category: numbers
    expect: {subject: maple, distance_m: 3}
  - text: "Shoot the perfume bottle from 50 cm away."
    category: numbers
    expect: {subject: perfume bottle, distance_m: 0.5}
  - text: "Back up about ten feet from the van and shoot."
    category: numbers
    expect: {subject: van, distance_m: 3.048}
  - text: "Raise the camera to 30 degrees above the kettle."
    category: numbers
    expect: {subject: kettle, phi: 30}
  - text: "Move 45 degrees to my right around the fire hydrant and shoot it."
    category: numbers
    expect: {subject: fire hydrant, theta: viewer-right, theta_deg: 45}
  - text: "Make the clock fill a quarter of the frame."
    category: numbers
    expect: {subject: clock, fill: 0.25}
  - text: "Go 20 degrees round to the goat's left."
    category: numbers
    expect: {subject: goat, theta: subject-left, theta_deg: 20}
  - text: "Take the bike from 2.5 m away."
    category: numbers
    expect: {subject: bike, distance_m: 2.5}
  - text: "Shoot the postcard from 18 inches."
    category: numbers
    expect: {subject: postcard, distance_m: 0.4572}
  - text: "Have the cactus take up about 70% of the picture."
    category: numbers
    expect: {subject: cactus, fill: 0.7}
  - text: "Look down at the pond from 60 degrees up."
    category: numbers
    expect: {subject: pond, phi: 60}
  - text: "Swing 90° to my left around the jeep and take it from there."
    category: numbers
    expect: {subject: jeep, theta: viewer-left, theta_deg: 90}

  # ---------------------------------------------------------------- conflicts
  - text: "Shoot the lamp from above and from below at once."
    category: conflicts
    expect: {subject: lamp, conflicts: [phi]}
  - text: "Do a tight close-up of the truck, but make it a wide shot."
    category: conflicts
    expect: {subject: truck, conflicts: [shot]}
  - text: "Photograph the poodle head-on, from directly behind."
    category: conflicts
    expect: {subject: poodle, conflicts: [theta]}
  - text: "Put the cup on the far left, and dead center."
    category: conflicts
    expect: {subject: cup, conflicts: [place]}
  - text: "An extreme close-up of the cottage showing the whole village around it."
    category: conflicts
    expect: {subject: cottage, conflicts: [shot]}
  - text: "Shoot straight down on the desk from a low angle."
    category: conflicts
    expect: {subject: desk, conflicts: [phi]}
  - text: "Put the cat in the top-right corner and in the bottom-left corner."
    category: conflicts
    expect: {subject: cat, conflicts: [place]}
  - text: "Get the nurse from head to toe, but only her face."
    category: conflicts
    expect: {subject: nurse, conflicts: [shot]}
  - text: "Shoot the tram from its left side and its right side in the same shot."
    category: conflicts
    expect: {subject: tram, conflicts: [theta]}
  - text: "Worm's-eye view of the rosebush, looking straight down at it."
    category: conflicts
    expect: {subject: rosebush, conflicts: [phi]}
  - text: "Frame the cello in profile, straight on from the front."
    category: conflicts
    expect: {subject: cello, conflicts: [theta]}
  - text: "Keep the sailboat at the very top of the frame and also at the very bottom."
    category: conflicts
    expect: {subject: sailboat, conflicts: [place]}

  # ---------------------------------------------------------------- relations
  - text: "Photograph the vase in front of the window."
    category: relations
    expect: {subject: vase, relation: {kind: in_front_of, objects: [vase, window]}}
  - text: "OTS shot: the bride, over the groom's shoulder."
    category: relations
    expect: {relation: {kind: over_shoulder, objects: [bride, groom]}}
  - text: "ugh just get the cat and the dog side by side already"
    category: relations
    expect: {relation: {kind: side_by_side, objects: [cat, dog]}}
  - text: "Get the climber with the mountains in the background."
    category: relations
    expect: {subject: climber, relation: {kind: in_background, objects: [climber, mountains]}}
  - text: "The mug should be to the left of the laptop."
    category: relations
    expect: {relation: {kind: left_right, objects: [mug, laptop]}}
  - text: "Shoot the bicycle parked behind the bench."
    category: relations
    expect: {subject: bicycle, relation: {kind: behind, objects: [bicycle, bench]}}
  - text: "Photo of the couple with the Eiffel Tower in the background."
    category: relations
    expect: {subject: couple, relation: {kind: in_background, objects: [couple, Eiffel Tower]}}
  - text: "Shoot the chessboard over the player's shoulder."
    category: relations
    expect: {relation: {kind: over_shoulder, objects: [chessboard, player]}}
  - text: "Kindly get the kettle and the toaster next to each other in the shot."
    category: relations
    expect: {relation: {kind: side_by_side, objects: [kettle, toaster]}}
  - text: "I want the candle in front of the mirror."
    category: relations
    expect: {subject: candle, relation: {kind: in_front_of, objects: [candle, mirror]}}
  - text: "Please make photo of the boy who is standing behind the fence."
    category: relations
    expect: {subject: boy, relation: {kind: behind, objects: [boy, fence]}}
  - text: "Frame it so the taxi is left of the bus."
    category: relations
    expect: {relation: {kind: left_right, objects: [taxi, bus]}}
  - text: "Shoot the wheelbarrow with the cottage in the background."
    category: relations
    expect: {subject: wheelbarrow, relation: {kind: in_background, objects: [wheelbarrow, cottage]}}
