# Second evaluation set for the instruction parser (issue 21), written by a helper without reading the parser or the first set. Scored once untuned (75%), then used for development like the first.
# Each case lists only the slots it asserts; a slot given as null must stay unset.
cases:
  # ---------------------------------------------------------------- shot_size
  - text: "Can you grab a shot of the cyclist from the waist up?"
    category: shot_size
    expect: {subject: cyclist, shot: medium}
  - text: "Get the whole skateboarder in frame, helmet to sneakers, with just a little room around him."
    category: shot_size
    expect: {subject: skateboarder, shot: full}
  - text: "I want the lighthouse tiny against a huge sky and sea."
    category: shot_size
    expect: {subject: lighthouse, shot: wide}
  - text: "Macro of the dewdrop on the leaf, as close as the lens allows."
    category: shot_size
    expect: {subject: dewdrop, shot: extreme close-up}
  - text: "Full-length shot of the ballerina, toes included."
    category: shot_size
    expect: {subject: ballerina, shot: full}
  - text: "Establishing shot of the farmhouse with all the fields around it."
    category: shot_size
    expect: {subject: farmhouse, shot: wide}
  - text: "Just her face, please. The girl holding the umbrella."
    category: shot_size
    expect: {subject: girl, shot: close-up}
  - text: "Medium shot of the chef at the stove."
    category: shot_size
    expect: {subject: chef, shot: medium}
  - text: "Take a head-to-toe picture of the groom."
    category: shot_size
    expect: {subject: groom, shot: full}
  - text: "Pull way back so the hiker is only a small figure on the ridge."
    category: shot_size
    expect: {subject: hiker, shot: wide}
  - text: "Frame the barista from mid-chest up."
    category: shot_size
    expect: {subject: barista, shot: medium close-up}
  - text: "Fit the whole giraffe in, top of its head to its hooves, nothing cut off."
    category: shot_size
    expect: {subject: giraffe, shot: full}
  - text: "Could you do a nice close-up of the toaster?"
    category: shot_size
    expect: {subject: toaster, shot: close-up}
  # ----------------------------------------------------------- vertical_angle
  - text: "Shoot the birthday cake straight down from above."
    category: vertical_angle
    expect: {subject: birthday cake, phi: top-down}
  - text: "Get down low and shoot up at the fire truck."
    category: vertical_angle
    expect: {subject: fire truck, phi: low}
  - text: "Flat lay of the breakfast tray, please."
    category: vertical_angle
    expect: {subject: breakfast tray, phi: top-down}
  - text: "Get down to the puppy's eye level for this one."
    category: vertical_angle
    expect: {subject: puppy, phi: eye-level}
  - text: "Shoot the skyscraper from the pavement at its base, pointing almost straight up."
    category: vertical_angle
    expect: {subject: skyscraper, phi: worm}
  - text: "Slightly high angle on the man reading the newspaper."
    category: vertical_angle
    expect: {subject: man, phi: high}
  - text: "Worm's-eye view of the oak tree."
    category: vertical_angle
    expect: {subject: oak tree, phi: worm}
  - text: "Shoot the sneakers from directly overhead."
    category: vertical_angle
    expect: {subject: sneakers, phi: top-down}
  - text: "Stand up and look down at the cat from your normal standing height."
    category: vertical_angle
    expect: {subject: cat, phi: high}
  - text: "Keep the lens level with the singer's eyes."
    category: vertical_angle
    expect: {subject: singer, phi: eye-level}
  - text: "Low-angle shot of the motorcycle."
    category: vertical_angle
    expect: {subject: motorcycle, phi: low}
  - text: "Lie flat on the grass and point the camera straight up at the kite."
    category: vertical_angle
    expect: {subject: kite, phi: worm}
  - text: "From a little above, looking down at the soup bowl at an angle."
    category: vertical_angle
    expect: {subject: soup bowl, phi: high}
  # ---------------------------------------------------------------- direction
  - text: "Shoot the statue from behind."
    category: direction
    expect: {subject: statue, theta: back}
  - text: "I want the dancer in profile."
    category: direction
    expect: {subject: dancer, theta: profile}
  - text: "Face-on shot of the vending machine."
    category: direction
    expect: {subject: vending machine, theta: front}
  - text: "Three-quarter view of the sports car."
    category: direction
    expect: {subject: sports car, theta: three-quarter}
  - text: "Move around to the horse's left side and shoot from there."
    category: direction
    expect: {subject: horse, theta: subject-left}
  - text: "Take it from the right of the bicycle, my right as I'm looking at it."
    category: direction
    expect: {subject: bicycle, theta: viewer-right}
  - text: "Photograph the boy from his right."
    category: direction
    expect: {subject: boy, theta: subject-right}
  - text: "Show me the back of the armchair."
    category: direction
    expect: {subject: armchair, theta: back}
  - text: "Side view of the sofa please."
    category: direction
    expect: {subject: sofa, theta: profile}
  - text: "Shoot the owl head-on."
    category: direction
    expect: {subject: owl, theta: front}
  - text: "Step around to my left a bit and then shoot the fountain."
    category: direction
    expect: {subject: fountain, theta: viewer-left}
  - text: "Shoot the bus from a front corner so both the front and one side show."
    category: direction
    expect: {subject: bus, theta: three-quarter}
  # ---------------------------------------------------------------- placement
  - text: "Put the lamp in the left third of the frame."
    category: placement
    expect: {subject: lamp, place: left third}
  - text: "Keep the sailboat dead center."
    category: placement
    expect: {subject: sailboat, place: center}
  - text: "Leave plenty of empty sky above the hot-air balloon."
    category: placement
    expect: {subject: hot-air balloon, place: bottom}
  - text: "Place the kitten in the lower right corner."
    category: placement
    expect: {subject: kitten, place: lower-right quadrant}
  - text: "Frame the vase on the right side of the picture, with the window taking up the rest."
    category: placement
    expect: {subject: vase, place: right}
  - text: "Have the paraglider up in the top left of the picture."
    category: placement
    expect: {subject: paraglider, place: upper-left quadrant}
  - text: "Rule of thirds, runner on the right third line."
    category: placement
    expect: {subject: runner, place: right third}
  - text: "Put the coffee cup at the bottom of the frame."
    category: placement
    expect: {subject: coffee cup, place: bottom}
  - text: "Leave lots of negative space on the left of the frame, with the heron on the other side."
    category: placement
    expect: {subject: heron, place: right}
  - text: "Center the clock in the shot."
    category: placement
    expect: {subject: clock, place: center}
  - text: "Put the moon up in the top-right corner."
    category: placement
    expect: {subject: moon, place: upper-right quadrant}
  - text: "The candle should sit in the lower left of the frame."
    category: placement
    expect: {subject: candle, place: lower-left quadrant}
  - text: "Put the apple on the left of the frame and the pear on the right."
    category: placement
    expect: {placements: [{object: apple, place: left}, {object: pear, place: right}]}
  # ---------------------------------------------------------------- modifiers
  - text: "Take a picture of the wide-brimmed hat."
    category: modifiers
    expect: {subject: hat, shot: null}
  - text: "Snap the low stool in the corner."
    category: modifiers
    expect: {subject: stool, phi: null}
  - text: "Take a photo of my close friend at the bar."
    category: modifiers
    expect: {subject: friend, shot: null}
  - text: "Photograph the high chair in the kitchen."
    category: modifiers
    expect: {subject: high chair, phi: null}
  - text: "Take a shot of the front door."
    category: modifiers
    expect: {subject: front door, theta: null}
  - text: "Photograph the side table next to the bed."
    category: modifiers
    expect: {subject: side table, theta: null}
  - text: "Picture of the left shoe, please."
    category: modifiers
    expect: {subject: shoe, place: null, theta: null}
  - text: "Take a photo of the top hat."
    category: modifiers
    expect: {subject: top hat, phi: null, place: null}
  - text: "Photograph the tightrope walker."
    category: modifiers
    expect: {subject: tightrope walker, shot: null}
  - text: "Take a photo of the wide-angle lens on the desk."
    category: modifiers
    expect: {subject: lens, shot: null}
  - text: "Photograph the overhead projector."
    category: modifiers
    expect: {subject: overhead projector, phi: null}
  - text: "Get a shot of the center console in the truck."
    category: modifiers
    expect: {subject: center console, place: null}
  # -------------------------------------------------------------------- moods
  - text: "Make the bodybuilder look powerful and imposing by shooting up at him from below."
    category: moods
    expect: {subject: bodybuilder, phi: low}
  - text: "Something moody and dark of the abandoned factory."
    category: moods
    expect: {subject: factory}
  - text: "Make the lamb look small and vulnerable, looking down on it."
    category: moods
    expect: {subject: lamb, phi: high}
  - text: "A cozy, warm picture of the fireplace."
    category: moods
    expect: {subject: fireplace}
  - text: "A dreamy, soft-focus portrait of my grandmother."
    category: moods
    expect: {subject: grandmother}
  - text: "Capture the loneliness of the bench, tiny in the empty park."
    category: moods
    expect: {subject: bench, shot: wide}
  - text: "I want the tiger to feel intimate and intense, so fill the frame with its face."
    category: moods
    expect: {subject: tiger, shot: close-up}
  - text: "Playful, fun shot of the golden retriever."
    category: moods
    expect: {subject: golden retriever}
  - text: "A nostalgic photo of the old typewriter."
    category: moods
    expect: {subject: typewriter}
  - text: "Romantic shot of the couple on the bridge at sunset."
    category: moods
    expect: {subject: couple}
  - text: "Calm, minimalist shot of the teacup."
    category: moods
    expect: {subject: teacup}
  - text: "Make it creepy. The doll on the rocking chair."
    category: moods
    expect: {subject: doll}
  # ------------------------------------------------------------- multi_clause
  - text: "Take a close-up of the parrot from a low angle and put it on the left third."
    category: multi_clause
    expect: {subject: parrot, shot: close-up, phi: low, place: left third}
  - text: "I want the whole tractor in, shot from the side, with it sitting dead center."
    category: multi_clause
    expect: {subject: tractor, shot: full, theta: profile, place: center}
  - text: "First move behind the sculpture, then shoot down at it from a high angle."
    category: multi_clause
    expect: {subject: sculpture, theta: back, phi: high}
  - text: "Wide shot of the cabin, eye level, cabin on the right third."
    category: multi_clause
    expect: {subject: cabin, shot: wide, phi: eye-level, place: right third}
  - text: "Go straight overhead on the pizza and keep it centered."
    category: multi_clause
    expect: {subject: pizza, phi: top-down, place: center}
  - text: "Shoot the jogger in profile, waist up, from slightly below."
    category: multi_clause
    expect: {subject: jogger, theta: profile, shot: medium, phi: low}
  - text: "Get the lamp post from the front at a low angle, and leave empty space to the left of it in the frame."
    category: multi_clause
    expect: {subject: lamp post, theta: front, phi: low, place: right}
  - text: "Put the guitarist in the bottom-right corner and shoot from his left side."
    category: multi_clause
    expect: {subject: guitarist, place: lower-right quadrant, theta: subject-left}
  - text: "Three-quarter view of the pickup truck, from a bit above, whole truck in shot."
    category: multi_clause
    expect: {subject: pickup truck, theta: three-quarter, phi: high, shot: full}
  - text: "Professor from the chest up, at eye level, and frame him on the left."
    category: multi_clause
    expect: {subject: professor, shot: medium close-up, phi: eye-level, place: left}
  - text: "Shoot the ferris wheel from far away so it's small in the scene, and put it in the upper left."
    category: multi_clause
    expect: {subject: ferris wheel, shot: wide, place: upper-left quadrant}
  - text: "Come around to the front of the robot vacuum, get down low, and fill the frame with it."
    category: multi_clause
    expect: {subject: robot vacuum, theta: front, phi: low, shot: close-up}
  # ----------------------------------------------------------------- negation
  - text: "Photograph the clock tower, but not from a low angle."
    category: negation
    expect: {subject: clock tower, not: {phi: low}}
  - text: "Don't do a close-up of the baby; I want more of the room."
    category: negation
    expect: {subject: baby, not: {shot: close-up}}
  - text: "Anything but a top-down shot of the salad."
    category: negation
    expect: {subject: salad, not: {phi: top-down}}
  - text: "Shoot the dog, just not from behind."
    category: negation
    expect: {subject: dog, not: {theta: back}}
  - text: "Avoid putting the vase in the center."
    category: negation
    expect: {subject: vase, not: {place: center}}
  - text: "No profile shots of the actor, please."
    category: negation
    expect: {subject: actor, not: {theta: profile}}
  - text: "Skip the eye-level angle for the scooter, it looks boring."
    category: negation
    expect: {subject: scooter, not: {phi: eye-level}}
  - text: "Never go wide on the hummingbird."
    category: negation
    expect: {subject: hummingbird, not: {shot: wide}}
  - text: "Shoot the couch from the front, not from the side."
    category: negation
    expect: {subject: couch, theta: front, not: {theta: profile}}
  - text: "Don't shoot straight down on the tent."
    category: negation
    expect: {subject: tent, not: {phi: top-down}}
  - text: "Not a full-length shot of the waiter this time."
    category: negation
    expect: {subject: waiter, not: {shot: full}}
  - text: "Let's not do a low angle on the toddler."
    category: negation
    expect: {subject: toddler, not: {phi: low}}
  # --------------------------------------------------------------- no_meaning
  - text: "asdfgh jkl"
    category: no_meaning
    expect: {no_meaning: true}
  - text: "Hi! How's your day going?"
    category: no_meaning
    expect: {no_meaning: true}
  - text: "Do that thing again."
    category: no_meaning
    expect: {no_meaning: true}
  - text: "Hmm, let me think..."
    category: no_meaning
    expect: {no_meaning: true}
  - text: "ok"
    category: no_meaning
    expect: {no_meaning: true}
  - text: "Thanks, that was great."
    category: no_meaning
    expect: {no_meaning: true}
  - text: "lorem ipsum dolor sit amet"
    category: no_meaning
    expect: {no_meaning: true}
  - text: "???"
    category: no_meaning
    expect: {no_meaning: true}
  - text: "Whatever you want, really."
    category: no_meaning
    expect: {no_meaning: true}
  - text: "Is it going to rain tomorrow?"
    category: no_meaning
    expect: {no_meaning: true}
  - text: "blah blah blah"
    category: no_meaning
    expect: {no_meaning: true}
  - text: "Wait, hold on a sec."
    category: no_meaning
    expect: {no_meaning: true}
  # ---------------------------------------------------------------- non_ascii
  - text: "Please take a close-up of the croissant 🥐"
    category: non_ascii
    expect: {subject: croissant, shot: close-up}
  - text: "Shoot the café's awning from a low angle."
    category: non_ascii
    expect: {subject: awning, phi: low}
  - text: "Full shot of the señora in the red dress."
    category: non_ascii
    expect: {subject: señora, shot: full}
  - text: "Get the piñata from directly above 🎉"
    category: non_ascii
    expect: {subject: piñata, phi: top-down}
  - text: "Take a photo of the 猫 from the side"
    category: non_ascii
    expect: {theta: profile}
  - text: "Could you shoot the crème brûlée top-down?"
    category: non_ascii
    expect: {subject: crème brûlée, phi: top-down}
  - text: "Wide shot of the château, please 🏰"
    category: non_ascii
    expect: {subject: château, shot: wide}
  - text: "Put the jalapeño on the left third."
    category: non_ascii
    expect: {subject: jalapeño, place: left third}
  - text: "Фото of the dog from behind pls"
    category: non_ascii
    expect: {subject: dog, theta: back}
  - text: "Shoot the Fußball from low 📸"
    category: non_ascii
    expect: {phi: low}
  - text: "Take a picture of the jar – centred – please"
    category: non_ascii
    expect: {subject: jar, place: center}
  - text: "Eye-level shot of the koi pond 🐟"
    category: non_ascii
    expect: {subject: koi pond, phi: eye-level}
  - text: "Take a “hero” shot of the trophy from below"
    category: non_ascii
    expect: {subject: trophy, phi: low}
  # ------------------------------------------------------------------ numbers
  - text: "Shoot the chair from 2 metres away."
    category: numbers
    expect: {subject: chair, distance_m: 2}
  - text: "Stand about 6 feet from the mailbox."
    category: numbers
    expect: {subject: mailbox, distance_m: 1.8288}
  - text: "Camera 50 cm from the perfume bottle."
    category: numbers
    expect: {subject: perfume bottle, distance_m: 0.5}
  - text: "The watch should fill half the frame."
    category: numbers
    expect: {subject: watch, fill: 0.5}
  - text: "Have the pumpkin take up about a quarter of the picture."
    category: numbers
    expect: {subject: pumpkin, fill: 0.25}
  - text: "Shoot the robot from 30 degrees above."
    category: numbers
    expect: {subject: robot, phi: 30}
  - text: "Move 45 degrees to my right and photograph the mannequin."
    category: numbers
    expect: {subject: mannequin, theta: viewer-right, theta_deg: 45}
  - text: "Go 90 degrees around to the cat's left."
    category: numbers
    expect: {subject: cat, theta: subject-left, theta_deg: 90}
  - text: "Elevation of 60 degrees, looking down at the flower pot."
    category: numbers
    expect: {subject: flower pot, phi: 60}
  - text: "Take the shot from 18 inches away from the muffin."
    category: numbers
    expect: {subject: muffin, distance_m: 0.4572}
  - text: "Put the camera at minus 15 degrees elevation, aimed up at the lantern."
    category: numbers
    expect: {subject: lantern, phi: -15}
  - text: "From 1.5 m, photograph the goat."
    category: numbers
    expect: {subject: goat, distance_m: 1.5}
  # ---------------------------------------------------------------- conflicts
  - text: "Shoot the bridge from above and from below."
    category: conflicts
    expect: {subject: bridge, conflicts: [phi]}
  - text: "Close-up of the camel, but I want it tiny in a huge landscape."
    category: conflicts
    expect: {subject: camel, conflicts: [shot]}
  - text: "Photograph the car from the front and from behind at once."
    category: conflicts
    expect: {subject: car, conflicts: [theta]}
  - text: "Put the ball in the top left and in the bottom right."
    category: conflicts
    expect: {subject: ball, conflicts: [place]}
  - text: "Straight down on the pancakes, but low angle looking up."
    category: conflicts
    expect: {subject: pancakes, conflicts: [phi]}
  - text: "Center the mug, and put it on the left edge."
    category: conflicts
    expect: {subject: mug, conflicts: [place]}
  - text: "Wide shot of the key, filling the frame with just the key."
    category: conflicts
    expect: {subject: key, conflicts: [shot]}
  - text: "Shoot the girl in profile, facing the camera straight on."
    category: conflicts
    expect: {subject: girl, conflicts: [theta]}
  - text: "Worm's-eye view of the laptop, taken from directly overhead."
    category: conflicts
    expect: {subject: laptop, conflicts: [phi]}
  - text: "Head-to-toe shot of the soldier, just his eyes."
    category: conflicts
    expect: {subject: soldier, conflicts: [shot]}
  - text: "Eye level with the rabbit but a high angle."
    category: conflicts
    expect: {subject: rabbit, conflicts: [phi]}
  - text: "From the back of the scarecrow, showing its face head-on."
    category: conflicts
    expect: {subject: scarecrow, conflicts: [theta]}
  # ---------------------------------------------------------------- relations
  - text: "Photograph the cat in front of the fireplace."
    category: relations
    expect: {subject: cat, relation: {kind: in_front_of, objects: [cat, fireplace]}}
  - text: "Get the boy hiding behind the curtain."
    category: relations
    expect: {subject: boy, relation: {kind: behind, objects: [boy, curtain]}}
  - text: "Over the nurse's shoulder, show the monitor."
    category: relations
    expect: {subject: monitor, relation: {kind: over_shoulder, objects: [monitor, nurse]}}
  - text: "The bride and groom standing side by side."
    category: relations
    expect: {relation: {kind: side_by_side, objects: [bride, groom]}}
  - text: "Get the cyclist with the Eiffel Tower in the background."
    category: relations
    expect: {subject: cyclist, relation: {kind: in_background, objects: [cyclist, Eiffel Tower]}}
  - text: "Teapot on the left, cup on the right."
    category: relations
    expect: {relation: {kind: left_right, objects: [teapot, cup]}}
  - text: "Shoot the vase in front of the mirror."
    category: relations
    expect: {subject: vase, relation: {kind: in_front_of, objects: [vase, mirror]}}
  - text: "Frame the coach over the player's shoulder."
    category: relations
    expect: {subject: coach, relation: {kind: over_shoulder, objects: [coach, player]}}
  - text: "The horse, with the barn in the background."
    category: relations
    expect: {subject: horse, relation: {kind: in_background, objects: [horse, barn]}}
  - text: "Put the candle behind the wine glass."
    category: relations
    expect: {relation: {kind: behind, objects: [candle, wine glass]}}
  - text: "laptop left, phone right"
    category: relations
    expect: {relation: {kind: left_right, objects: [laptop, phone]}}
  - text: "Put the toy car in front of the bookshelf."
    category: relations
    expect: {relation: {kind: in_front_of, objects: [toy car, bookshelf]}}
