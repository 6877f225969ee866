# Evaluation set for the instruction parser (issue 21). Written from photography shot-size,
# angle and composition guides and everyday requests, not from the parser's lexicon.
# Each case lists only the slots it asserts; a slot given as null must stay unset.
cases:
  # ---------------------------------------------------------------- shot_size
  - text: "Could you get a tight head-and-shoulders shot of the woman by the window?"
    category: shot_size
    expect: {subject: woman, shot: close-up}
  - text: "Extreme close-up of the old pocket watch, please."
    category: shot_size
    expect: {subject: pocket watch, shot: extreme close-up}
  - text: "Go in as tight as you possibly can on the silver ring, so only the engraving shows."
    category: shot_size
    expect: {subject: ring, shot: extreme close-up}
  - text: "I'd like a macro-style detail shot of the snail."
    category: shot_size
    expect: {subject: snail, shot: extreme close-up}
  - text: "Give me an ECU of the postage stamp."
    category: shot_size
    expect: {subject: postage stamp, shot: extreme close-up}
  - text: "Zoom in on the cupcake."
    category: shot_size
    expect: {subject: cupcake, shot: close-up}
  - text: "Fill the frame with the sunflower."
    category: shot_size
    expect: {subject: sunflower, shot: close-up}
  - text: "Take a close-up of my dog."
    category: shot_size
    expect: {subject: dog, shot: close-up}
  - text: "Close up on the baby, please."
    category: shot_size
    expect: {subject: baby, shot: close-up}
  - text: "Can you do a close shot of the red mug?"
    category: shot_size
    expect: {subject: mug, shot: close-up}
  - text: "Frame the toddler tightly so his face fills most of the picture."
    category: shot_size
    expect: {subject: toddler, shot: close-up}
  - text: "Photograph the bonsai tree close up."
    category: shot_size
    expect: {subject: bonsai tree, shot: close-up}
  - text: "Tight shot of the tennis ball."
    category: shot_size
    expect: {subject: tennis ball, shot: close-up}
  - text: "Go in close on the teddy bear."
    category: shot_size
    expect: {subject: teddy bear, shot: close-up}
  - text: "Could I have a close-up of grandma's old teapot?"
    category: shot_size
    expect: {subject: teapot, shot: close-up}
  - text: "Close-up, the brass doorknob."
    category: shot_size
    expect: {subject: doorknob, shot: close-up}
  - text: "Medium close-up of the newsreader, from the chest up."
    category: shot_size
    expect: {subject: newsreader, shot: medium close-up}
  - text: "Get the bride from the chest up."
    category: shot_size
    expect: {subject: bride, shot: medium close-up}
  - text: "A bust shot of the old sailor."
    category: shot_size
    expect: {subject: sailor, shot: medium close-up}
  - text: "Could you frame the teacher from about mid-chest to just above her head?"
    category: shot_size
    expect: {subject: teacher, shot: medium close-up}
  - text: "Medium shot of the barista, waist up."
    category: shot_size
    expect: {subject: barista, shot: medium}
  - text: "Take the chef from the waist up."
    category: shot_size
    expect: {subject: chef, shot: medium}
  - text: "A mid shot of the postman, please."
    category: shot_size
    expect: {subject: postman, shot: medium}
  - text: "Half-body shot of my grandad."
    category: shot_size
    expect: {subject: grandad, shot: medium}
  - text: "Get a medium shot of the vending machine."
    category: shot_size
    expect: {subject: vending machine, shot: medium}
  - text: "Do a cowboy shot of the sheriff, from mid-thigh up."
    category: shot_size
    expect: {subject: sheriff, shot: medium}
  - text: "Frame the guitarist from the knees up."
    category: shot_size
    expect: {subject: guitarist, shot: medium}
  - text: "A full-length shot of the dancer."
    category: shot_size
    expect: {subject: dancer, shot: full}
  - text: "Get the whole of the scarecrow in frame, head to toe."
    category: shot_size
    expect: {subject: scarecrow, shot: full}
  - text: "Full shot of the little wooden robot, top to bottom."
    category: shot_size
    expect: {subject: robot, shot: full}
  - text: "Show all of my son, from his shoes to the top of his hat."
    category: shot_size
    expect: {subject: son, shot: full}
  - text: "I need a full body shot of the mannequin."
    category: shot_size
    expect: {subject: mannequin, shot: full}
  - text: "Head-to-toe picture of the ballerina, please."
    category: shot_size
    expect: {subject: ballerina, shot: full}
  - text: "Shoot the skateboarder full length so his board is in the picture too."
    category: shot_size
    expect: {subject: skateboarder, shot: full}
  - text: "Take a wide shot of the farmhouse."
    category: shot_size
    expect: {subject: farmhouse, shot: wide}
  - text: "An establishing shot of the lighthouse and the cliffs around it."
    category: shot_size
    expect: {subject: lighthouse, shot: wide}
  - text: "Pull way back so we see the tractor and the whole field around it."
    category: shot_size
    expect: {subject: tractor, shot: wide}
  - text: "Could you zoom out and get the bakery with the whole street in view?"
    category: shot_size
    expect: {subject: bakery, shot: wide}
  - text: "Go wide on the sailing boat so the harbour is in shot."
    category: shot_size
    expect: {subject: sailing boat, shot: wide}
  - text: "Extreme wide shot of the tiny hut in the snow."
    category: shot_size
    expect: {subject: hut, shot: wide}
  - text: "Get a wide view of the greenhouse."
    category: shot_size
    expect: {subject: greenhouse, shot: wide}

  # ---------------------------------------------------------------- vertical_angle
  - text: "Overhead shot of the pizza."
    category: vertical_angle
    expect: {subject: pizza, phi: top-down}
  - text: "Bird's-eye view of the chessboard, please."
    category: vertical_angle
    expect: {subject: chessboard, phi: top-down}
  - text: "Do a flat lay of the breakfast tray."
    category: vertical_angle
    expect: {subject: breakfast tray, phi: top-down}
  - text: "Shoot straight down on the jigsaw puzzle."
    category: vertical_angle
    expect: {subject: jigsaw puzzle, phi: top-down}
  - text: "Could you take the map from directly above?"
    category: vertical_angle
    expect: {subject: map, phi: top-down}
  - text: "Top-down shot of the cutting board."
    category: vertical_angle
    expect: {subject: cutting board, phi: top-down}
  - text: "Hold the camera right above the soup bowl and point it straight down."
    category: vertical_angle
    expect: {subject: soup bowl, phi: top-down}
  - text: "Take the sushi from above."
    category: vertical_angle
    expect: {subject: sushi, phi: top-down}
  - text: "A bird's-eye shot of the model railway."
    category: vertical_angle
    expect: {subject: model railway, phi: top-down}
  - text: "Photograph the garden from above."
    category: vertical_angle
    expect: {subject: garden, phi: top-down}
  - text: "High-angle shot of the puppy."
    category: vertical_angle
    expect: {subject: puppy, phi: high}
  - text: "Shoot the toddler from slightly above, looking down at her."
    category: vertical_angle
    expect: {subject: toddler, phi: high}
  - text: "Could you take the vase from a bit higher, angled down at it?"
    category: vertical_angle
    expect: {subject: vase, phi: high}
  - text: "Look down on the sandcastle at an angle, not straight down."
    category: vertical_angle
    expect: {subject: sandcastle, phi: high, not: {phi: top-down}}
  - text: "Take the kitten from a high angle."
    category: vertical_angle
    expect: {subject: kitten, phi: high}
  - text: "Get up on a chair and shoot down at the Lego set."
    category: vertical_angle
    expect: {subject: Lego set, phi: high}
  - text: "A high shot looking down on the picnic blanket."
    category: vertical_angle
    expect: {subject: picnic blanket, phi: high}
  - text: "Shoot the rabbit at eye level."
    category: vertical_angle
    expect: {subject: rabbit, phi: eye-level}
  - text: "Get down to the dog's eye level and take his picture."
    category: vertical_angle
    expect: {subject: dog, phi: eye-level}
  - text: "Keep the camera level with the candle."
    category: vertical_angle
    expect: {subject: candle, phi: eye-level}
  - text: "At the doll's own height, take her photo."
    category: vertical_angle
    expect: {subject: doll, phi: eye-level}
  - text: "Eye-level shot of the shopkeeper."
    category: vertical_angle
    expect: {subject: shopkeeper, phi: eye-level}
  - text: "Hold the camera at the same height as the teacup."
    category: vertical_angle
    expect: {subject: teacup, phi: eye-level}
  - text: "Low-angle shot of the skyscraper."
    category: vertical_angle
    expect: {subject: skyscraper, phi: low}
  - text: "Shoot up at the statue from below."
    category: vertical_angle
    expect: {subject: statue, phi: low}
  - text: "Worm's-eye view of the sunflower."
    category: vertical_angle
    expect: {subject: sunflower, phi: low}
  - text: "Put the camera on the floor and look up at the Christmas tree."
    category: vertical_angle
    expect: {subject: Christmas tree, phi: low}
  - text: "Could you photograph the giraffe looking up at it?"
    category: vertical_angle
    expect: {subject: giraffe, phi: low}
  - text: "From ground level, angle up towards the motorbike."
    category: vertical_angle
    expect: {subject: motorbike, phi: low}
  - text: "A low angle on the plastic dinosaur, to make it look huge."
    category: vertical_angle
    expect: {subject: dinosaur, phi: low}
  - text: "Get right down below the bridge and shoot upwards at it."
    category: vertical_angle
    expect: {subject: bridge, phi: low}
  - text: "From underneath, looking up at the chandelier."
    category: vertical_angle
    expect: {subject: chandelier, phi: low}
  - text: "Take the fire engine from a low angle."
    category: vertical_angle
    expect: {subject: fire engine, phi: low}

  # ---------------------------------------------------------------- direction
  - text: "Photograph the robot from the front."
    category: direction
    expect: {subject: robot, theta: front}
  - text: "Face-on shot of the old clock."
    category: direction
    expect: {subject: clock, theta: front}
  - text: "Shoot the car head-on."
    category: direction
    expect: {subject: car, theta: front}
  - text: "Take the owl from the side it's facing."
    category: direction
    expect: {subject: owl, theta: front}
  - text: "Get the teddy bear straight from the front."
    category: direction
    expect: {subject: teddy bear, theta: front}
  - text: "A frontal view of the cathedral."
    category: direction
    expect: {subject: cathedral, theta: front}
  - text: "Shoot the horse from behind."
    category: direction
    expect: {subject: horse, theta: behind}
  - text: "Take the bicycle from the back."
    category: direction
    expect: {subject: bicycle, theta: behind}
  - text: "Rear view of the van, please."
    category: direction
    expect: {subject: van, theta: behind}
  - text: "Could you get the girl from behind, looking out over the lake?"
    category: direction
    expect: {subject: girl, theta: behind}
  - text: "Walk round to the back of the armchair and photograph it from there."
    category: direction
    expect: {subject: armchair, theta: behind}
  - text: "From the rear, the tractor."
    category: direction
    expect: {subject: tractor, theta: behind}
  - text: "Photograph the statue from its left side."
    category: direction
    expect: {subject: statue, theta: subject-left}
  - text: "Shoot the cat from her left."
    category: direction
    expect: {subject: cat, theta: subject-left}
  - text: "Take the man from his left side."
    category: direction
    expect: {subject: man, theta: subject-left}
  - text: "Get the doll's left side."
    category: direction
    expect: {subject: doll, theta: subject-left}
  - text: "Shoot the penguin from its right side."
    category: direction
    expect: {subject: penguin, theta: subject-right}
  - text: "Photograph my grandfather from his right."
    category: direction
    expect: {subject: grandfather, theta: subject-right}
  - text: "Get the puppy's right-hand side."
    category: direction
    expect: {subject: puppy, theta: subject-right}
  - text: "Take the teapot from the left."
    category: direction
    expect: {subject: teapot, theta: viewer-left}
  - text: "Shoot the lamp from the left-hand side."
    category: direction
    expect: {subject: lamp, theta: viewer-left}
  - text: "From camera left, please, photograph the guitar."
    category: direction
    expect: {subject: guitar, theta: viewer-left}
  - text: "Take the bike from the right."
    category: direction
    expect: {subject: bike, theta: viewer-right}
  - text: "Shoot the mailbox from the right-hand side."
    category: direction
    expect: {subject: mailbox, theta: viewer-right}
  - text: "Could you come at the globe from the right?"
    category: direction
    expect: {subject: globe, theta: viewer-right}
  - text: "Profile shot of the boy."
    category: direction
    expect: {subject: boy, theta: profile}
  - text: "Shoot the horse side-on."
    category: direction
    expect: {subject: horse, theta: profile}
  - text: "Take the sports car from the side."
    category: direction
    expect: {subject: sports car, theta: profile}
  - text: "A side view of the kettle."
    category: direction
    expect: {subject: kettle, theta: profile}
  - text: "Photograph the woman in profile."
    category: direction
    expect: {subject: woman, theta: profile}
  - text: "Three-quarter view of the armchair."
    category: direction
    expect: {subject: armchair, theta: three-quarter}
  - text: "Shoot the man at a three-quarter angle."
    category: direction
    expect: {subject: man, theta: three-quarter}
  - text: "Get the toaster from halfway between the front and the side."
    category: direction
    expect: {subject: toaster, theta: three-quarter}

  # ---------------------------------------------------------------- placement
  - text: "Put the mug in the centre of the frame."
    category: placement
    expect: {subject: mug, place: center}
  - text: "Centre the pumpkin."
    category: placement
    expect: {subject: pumpkin, place: center}
  - text: "Keep the candle dead center."
    category: placement
    expect: {subject: candle, place: center}
  - text: "Frame the kitten in the middle of the picture."
    category: placement
    expect: {subject: kitten, place: center}
  - text: "Frame the bunny right in the middle."
    category: placement
    expect: {subject: bunny, place: center}
  - text: "Place the sailboat on a third, rule-of-thirds style."
    category: placement
    expect: {subject: sailboat, place: thirds}
  - text: "Use the rule of thirds for the lighthouse."
    category: placement
    expect: {subject: lighthouse, place: thirds}
  - text: "Put the cactus off-centre."
    category: placement
    expect: {subject: cactus, place: thirds}
  - text: "Compose the shot of the horse using the rule of thirds."
    category: placement
    expect: {subject: horse, place: thirds}
  - text: "Put the apple in the top-left corner."
    category: placement
    expect: {subject: apple, place: upper-left quadrant}
  - text: "Place the keys in the upper right quadrant."
    category: placement
    expect: {subject: keys, place: upper-right quadrant}
  - text: "Keep the snail in the lower-left quarter of the frame."
    category: placement
    expect: {subject: snail, place: lower-left quadrant}
  - text: "The stapler should sit in the bottom-right corner."
    category: placement
    expect: {subject: stapler, place: lower-right quadrant}
  - text: "Put the rubber duck in the upper-left quadrant."
    category: placement
    expect: {subject: rubber duck, place: upper-left quadrant}
  - text: "Put the moon in the top right of the frame."
    category: placement
    expect: {subject: moon, place: upper-right quadrant}
  - text: "Place the lemon in the lower right quadrant."
    category: placement
    expect: {subject: lemon, place: lower-right quadrant}
  - text: "The pen goes in the top-left corner of the shot."
    category: placement
    expect: {subject: pen, place: upper-left quadrant}
  - text: "Put the vase on the left third."
    category: placement
    expect: {subject: vase, place: left third}
  - text: "Line the tree up on the right third of the frame."
    category: placement
    expect: {subject: tree, place: right third}
  - text: "Put the hot-air balloon in the top third."
    category: placement
    expect: {subject: hot-air balloon, place: top third}
  - text: "Keep the shoes in the bottom third of the picture."
    category: placement
    expect: {subject: shoes, place: bottom third}
  - text: "Place the lamp along the left-hand third line."
    category: placement
    expect: {subject: lamp, place: left third}
  - text: "Put the clock on the left side of the frame."
    category: placement
    expect: {subject: clock, place: left}
  - text: "Frame the child in the right half of the photo."
    category: placement
    expect: {subject: child, place: right}
  - text: "Keep the bird towards the top of the frame."
    category: placement
    expect: {subject: bird, place: top}
  - text: "Put the boots at the bottom of the shot."
    category: placement
    expect: {subject: boots, place: bottom}
  - text: "Put it off to the left, the jug I mean."
    category: placement
    expect: {subject: jug, place: left}
  - text: "Leave space on the right of the runner, so he has room to run into."
    category: placement
    expect: {subject: runner, place: left}
  - text: "Give the cyclist some leading room on the left."
    category: placement
    expect: {subject: cyclist, place: right}
  - text: "Leave lots of negative space above the little boat."
    category: placement
    expect: {subject: boat, place: bottom}
  - text: "Shoot the lone tree with plenty of empty sky to its left in the frame."
    category: placement
    expect: {subject: tree, place: right}
  - text: "Could you position the teapot slightly to the right?"
    category: placement
    expect: {subject: teapot, place: right}
  - text: "Keep the dog in the left half of the frame."
    category: placement
    expect: {subject: dog, place: left}
  - text: "Put the sign on the right-hand side of the picture."
    category: placement
    expect: {subject: sign, place: right}

  # ---------------------------------------------------------------- negation
  - text: "Photograph the bowl, but not from above."
    category: negation
    expect: {subject: bowl, not: {phi: top-down}}
  - text: "No close-ups of the cat, please."
    category: negation
    expect: {subject: cat, not: {shot: close-up}}
  - text: "Don't shoot the truck from behind."
    category: negation
    expect: {subject: truck, not: {theta: behind}}
  - text: "Frame the flower pot anything but centred."
    category: negation
    expect: {subject: flower pot, not: {place: center}}
  - text: "Avoid a low angle on the baby."
    category: negation
    expect: {subject: baby, not: {phi: low}}
  - text: "Rather than overhead, take the cake from the side."
    category: negation
    expect: {subject: cake, theta: profile, not: {phi: top-down}}
  - text: "Don't make it a close-up; I want the whole lamp."
    category: negation
    expect: {subject: lamp, not: {shot: close-up}}
  - text: "Not at eye level, please; shoot the parrot some other way."
    category: negation
    expect: {subject: parrot, not: {phi: eye-level}}
  - text: "I don't want a wide shot of the dog."
    category: negation
    expect: {subject: dog, not: {shot: wide}}
  - text: "Anything except a frontal view of the sofa."
    category: negation
    expect: {subject: sofa, not: {theta: front}}
  - text: "No overhead shots of the soup."
    category: negation
    expect: {subject: soup, not: {phi: top-down}}
  - text: "Photograph the bike, just not from the left."
    category: negation
    expect: {subject: bike, not: {theta: viewer-left}}
  - text: "Don't put the vase in the middle."
    category: negation
    expect: {subject: vase, not: {place: center}}
  - text: "Instead of a close-up, give me a wide shot of the cottage."
    category: negation
    expect: {subject: cottage, shot: wide, not: {shot: close-up}}
  - text: "Rather than from the front, shoot the statue from behind."
    category: negation
    expect: {subject: statue, theta: behind, not: {theta: front}}
  - text: "Shoot the tower without looking up at it."
    category: negation
    expect: {subject: tower, not: {phi: low}}
  - text: "Not in profile; take the singer some other way."
    category: negation
    expect: {subject: singer, not: {theta: profile}}
  - text: "Please avoid shooting the kettle from its right side."
    category: negation
    expect: {subject: kettle, not: {theta: subject-right}}
  - text: "Keep the candle out of the top-left corner."
    category: negation
    expect: {subject: candle, not: {place: upper-left quadrant}}
  - text: "I'd rather you didn't do a bird's-eye view of the garden."
    category: negation
    expect: {subject: garden, not: {phi: top-down}}
  - text: "Not a full-length shot of the dancer."
    category: negation
    expect: {subject: dancer, not: {shot: full}}
  - text: "Don't shoot down on the puppy; get on his level."
    category: negation
    expect: {subject: puppy, phi: eye-level, not: {phi: high}}
  - text: "The mug, not from directly above but from a high angle."
    category: negation
    expect: {subject: mug, phi: high, not: {phi: top-down}}
  - text: "Skip the rule of thirds and just centre the clock."
    category: negation
    expect: {subject: clock, place: center, not: {place: thirds}}
  - text: "Don't go in tight on the wedding cake."
    category: negation
    expect: {subject: wedding cake, not: {shot: close-up}}
  - text: "No extreme close-ups of the spider, it freaks me out."
    category: negation
    expect: {subject: spider, not: {shot: extreme close-up}}
  - text: "Avoid photographing the car from the rear."
    category: negation
    expect: {subject: car, not: {theta: behind}}
  - text: "Don't shoot it from below, the ceiling fan I mean."
    category: negation
    expect: {subject: ceiling fan, not: {phi: low}}
  - text: "Anything but a wide shot for the puppet."
    category: negation
    expect: {subject: puppet, not: {shot: wide}}
  - text: "Photograph the grandfather clock, but not at eye level and not from the front."
    category: negation
    expect: {subject: grandfather clock, not: {phi: eye-level, theta: front}}
  - text: "Not a medium shot; go for a full shot of the knight."
    category: negation
    expect: {subject: knight, shot: full, not: {shot: medium}}
  - text: "Not in the top left; put the pear in the bottom right instead."
    category: negation
    expect: {subject: pear, place: lower-right quadrant, not: {place: upper-left quadrant}}
  - text: "Don't forget to shoot the dog from above."
    category: negation
    expect: {subject: dog, phi: top-down, not: null}
  - text: "I don't mind how you frame it, just get the teapot from behind."
    category: negation
    expect: {subject: teapot, theta: behind, not: null}

  # ---------------------------------------------------------------- numbers
  - text: "Take the vase from 30 degrees above."
    category: numbers
    expect: {subject: vase, phi: 30}
  - text: "Shoot the statue from 20 degrees below."
    category: numbers
    expect: {subject: statue, phi: -20}
  - text: "Camera at 60° elevation, pointing at the cake."
    category: numbers
    expect: {subject: cake, phi: 60}
  - text: "Look down on the plate at 45 degrees."
    category: numbers
    expect: {subject: plate, phi: 45}
  - text: "Raise the camera to 15 degrees above the mug and shoot."
    category: numbers
    expect: {subject: mug, phi: 15}
  - text: "From 10° below eye level, photograph the robot."
    category: numbers
    expect: {subject: robot, phi: -10}
  - text: "Drop the camera 5 degrees below the toy train and shoot."
    category: numbers
    expect: {subject: toy train, phi: -5}
  - text: "Go 45 degrees to the left of the teddy bear."
    category: numbers
    expect: {subject: teddy bear, theta: viewer-left, theta_deg: 45}
  - text: "Move 30° to the right and shoot the kettle."
    category: numbers
    expect: {subject: kettle, theta: viewer-right, theta_deg: 30}
  - text: "Shoot the horse from 90 degrees to its left."
    category: numbers
    expect: {subject: horse, theta: subject-left, theta_deg: 90}
  - text: "Swing round 60 degrees to the man's right."
    category: numbers
    expect: {subject: man, theta: subject-right, theta_deg: 60}
  - text: "Twenty degrees to the left of the lamp, please."
    category: numbers
    expect: {subject: lamp, theta: viewer-left, theta_deg: 20}
  - text: "Take the toy car from 2 m away."
    category: numbers
    expect: {subject: toy car, distance_m: 2.0}
  - text: "Stand 50 cm back from the cupcake."
    category: numbers
    expect: {subject: cupcake, distance_m: 0.5}
  - text: "Shoot the dog from three feet away."
    category: numbers
    expect: {subject: dog, distance_m: 0.914}
  - text: "Photograph the bench from about 1.5 metres."
    category: numbers
    expect: {subject: bench, distance_m: 1.5}
  - text: "From 6 ft away, take the guitar."
    category: numbers
    expect: {subject: guitar, distance_m: 1.829}
  - text: "Keep the camera 30 centimetres from the watch."
    category: numbers
    expect: {subject: watch, distance_m: 0.3}
  - text: "Take the tractor from ten meters back."
    category: numbers
    expect: {subject: tractor, distance_m: 10.0}
  - text: "Shoot the flower from 200 mm away."
    category: numbers
    expect: {subject: flower, distance_m: 0.2}
  - text: "Half a metre from the teapot, please."
    category: numbers
    expect: {subject: teapot, distance_m: 0.5}
  - text: "Stand two feet away from the fish tank."
    category: numbers
    expect: {subject: fish tank, distance_m: 0.61}
  - text: "Shoot the sculpture from 18 inches."
    category: numbers
    expect: {subject: sculpture, distance_m: 0.457}
  - text: "A metre and a half from the piano, please."
    category: numbers
    expect: {subject: piano, distance_m: 1.5}
  - text: "Have the mug fill 60% of the frame."
    category: numbers
    expect: {subject: mug, fill: 0.6}
  - text: "The cat should take up about half of the picture."
    category: numbers
    expect: {subject: cat, fill: 0.5}
  - text: "Make the apple fill a quarter of the frame."
    category: numbers
    expect: {subject: apple, fill: 0.25}
  - text: "Let the building take up 80 percent of the shot."
    category: numbers
    expect: {subject: building, fill: 0.8}
  - text: "The clock should cover three quarters of the frame."
    category: numbers
    expect: {subject: clock, fill: 0.75}
  - text: "Shoot the vase from 1 m away at 30° above."
    category: numbers
    expect: {subject: vase, distance_m: 1.0, phi: 30}
  - text: "From 45° to the right and 2 metres back, take the scooter."
    category: numbers
    expect: {subject: scooter, theta: viewer-right, theta_deg: 45, distance_m: 2.0}
  - text: "Take the robot from 25 degrees above and 40 degrees to its left."
    category: numbers
    expect: {subject: robot, phi: 25, theta: subject-left, theta_deg: 40}
  - text: "The lamp should fill 40% of the frame, shot from 1.2 m."
    category: numbers
    expect: {subject: lamp, fill: 0.4, distance_m: 1.2}

  # ---------------------------------------------------------------- multi_clause
  - text: "Centre the cup and put the can in the upper-right quadrant."
    category: multi_clause
    expect: {placements: [{object: cup, place: center}, {object: can, place: upper-right quadrant}]}
  - text: "Put the apple on the left third; keep the knife at the bottom."
    category: multi_clause
    expect: {placements: [{object: apple, place: left third}, {object: knife, place: bottom}]}
  - text: "Put the orange in the top-left corner and the banana in the bottom-right corner."
    category: multi_clause
    expect: {placements: [{object: orange, place: upper-left quadrant}, {object: banana, place: lower-right quadrant}]}
  - text: "Keep the candle in the lower-left quadrant and the book in the upper-right quadrant."
    category: multi_clause
    expect: {placements: [{object: candle, place: lower-left quadrant}, {object: book, place: upper-right quadrant}]}
  - text: "Put the spoon in the top third, the bowl in the centre, and the napkin in the bottom third."
    category: multi_clause
    expect: {placements: [{object: spoon, place: top third}, {object: bowl, place: center}, {object: napkin, place: bottom third}]}
  - text: "Get the puppy and the kitten: puppy on the left third, kitten on the right third."
    category: multi_clause
    expect: {placements: [{object: puppy, place: left third}, {object: kitten, place: right third}]}
  - text: "Keep the jar in the left third and the lid in the right third."
    category: multi_clause
    expect: {placements: [{object: jar, place: left third}, {object: lid, place: right third}]}
  - text: "Take a close-up of the teapot from above, and keep it centred."
    category: multi_clause
    expect: {subject: teapot, shot: close-up, phi: top-down, place: center}
  - text: "From the front, at eye level, waist up: the chef."
    category: multi_clause
    expect: {subject: chef, theta: front, phi: eye-level, shot: medium}
  - text: "Overhead, centred, the mug."
    category: multi_clause
    expect: {subject: mug, phi: top-down, place: center}
  - text: "Shoot the dog from a low angle and put him on the left third."
    category: multi_clause
    expect: {subject: dog, phi: low, place: left third}
  - text: "Get a wide shot of the barn from the right and keep it on the right third."
    category: multi_clause
    expect: {subject: barn, shot: wide, theta: viewer-right, place: right third}
  - text: "Could you photograph the vase in profile, at eye level, filling half the frame?"
    category: multi_clause
    expect: {subject: vase, theta: profile, phi: eye-level, fill: 0.5}
  - text: "Full-length shot of the bride from behind, slightly off-centre."
    category: multi_clause
    expect: {subject: bride, shot: full, theta: behind, place: thirds}
  - text: "Medium close-up of the professor, three-quarter view, from slightly above."
    category: multi_clause
    expect: {subject: professor, shot: medium close-up, theta: three-quarter, phi: high}
  - text: "Move round to its left side, get down low, and shoot the motorbike."
    category: multi_clause
    expect: {subject: motorbike, theta: subject-left, phi: low}
  - text: "Take the lamp from 2 m away, at eye level, and centre it."
    category: multi_clause
    expect: {subject: lamp, distance_m: 2.0, phi: eye-level, place: center}
  - text: "A bird's-eye view of the map with the compass in the lower-right quadrant."
    category: multi_clause
    expect: {subject: map, phi: top-down, placements: [{object: compass, place: lower-right quadrant}]}
  - text: "Shoot the guitar from behind and low down, and make it fill 70% of the frame."
    category: multi_clause
    expect: {subject: guitar, theta: behind, phi: low, fill: 0.7}
  - text: "Close-up of the kitten, from the front, in the centre."
    category: multi_clause
    expect: {subject: kitten, shot: close-up, theta: front, place: center}
  - text: "Take my daughter from the waist up at eye level; keep her on the left third."
    category: multi_clause
    expect: {subject: daughter, shot: medium, phi: eye-level, place: left third}
  - text: "I'd like the cake from directly above, and then put it right in the middle of the frame."
    category: multi_clause
    expect: {subject: cake, phi: top-down, place: center}
  - text: "Go wide on the church from a low angle, putting it in the top third."
    category: multi_clause
    expect: {subject: church, shot: wide, phi: low, place: top third}
  - text: "Extreme close-up of the coin, shot straight down."
    category: multi_clause
    expect: {subject: coin, shot: extreme close-up, phi: top-down}
  - text: "Photograph the scooter side-on at eye level, and keep it in the bottom third."
    category: multi_clause
    expect: {subject: scooter, theta: profile, phi: eye-level, place: bottom third}
  - text: "Shoot the tortoise from its right side, from 40 cm away, and keep it centred."
    category: multi_clause
    expect: {subject: tortoise, theta: subject-right, distance_m: 0.4, place: center}
  - text: "Full shot of the snowman, from the front, slightly from above."
    category: multi_clause
    expect: {subject: snowman, shot: full, theta: front, phi: high}
  - text: "Put the glass in the lower-right quadrant and shoot it from a high angle."
    category: multi_clause
    expect: {subject: glass, place: lower-right quadrant, phi: high}
  - text: "Medium shot of the mechanic from the left, with him off-centre."
    category: multi_clause
    expect: {subject: mechanic, shot: medium, theta: viewer-left, place: thirds}
  - text: "Put the watch dead centre, take it from the front, and go in close."
    category: multi_clause
    expect: {subject: watch, place: center, theta: front, shot: close-up}
  - text: "Shoot the ship from 30 degrees below, wide, with it in the upper-left quadrant."
    category: multi_clause
    expect: {subject: ship, phi: -30, shot: wide, place: upper-left quadrant}
  - text: "Low angle, three-quarter view, full length: the footballer."
    category: multi_clause
    expect: {subject: footballer, phi: low, theta: three-quarter, shot: full}
  - text: "Shoot the plant looking down at 45 degrees and place it in the bottom-left corner."
    category: multi_clause
    expect: {subject: plant, phi: 45, place: lower-left quadrant}

  # ---------------------------------------------------------------- conflicts
  - text: "Shoot the vase from above and from below."
    category: conflicts
    expect: {subject: vase, conflicts: [phi]}
  - text: "A close-up wide shot of the barn."
    category: conflicts
    expect: {subject: barn, conflicts: [shot]}
  - text: "Centre the lamp in the top-left corner."
    category: conflicts
    expect: {subject: lamp, conflicts: [place]}
  - text: "Get the car from the front and from the back at the same time."
    category: conflicts
    expect: {subject: car, conflicts: [theta]}
  - text: "An overhead worm's-eye view of the cake."
    category: conflicts
    expect: {subject: cake, conflicts: [phi]}
  - text: "An extreme close-up establishing shot of the church."
    category: conflicts
    expect: {subject: church, conflicts: [shot]}
  - text: "Put the dog in the bottom-right corner and also in the top third."
    category: conflicts
    expect: {subject: dog, conflicts: [place]}
  - text: "From directly overhead at eye level, the chessboard."
    category: conflicts
    expect: {subject: chessboard, conflicts: [phi]}
  - text: "Low angle, high angle, the statue."
    category: conflicts
    expect: {subject: statue, conflicts: [phi]}
  - text: "Shoot the horse in profile, straight from the front."
    category: conflicts
    expect: {subject: horse, conflicts: [theta]}
  - text: "A macro shot of the whole garden, wide enough to see the fence."
    category: conflicts
    expect: {subject: garden, conflicts: [shot]}
  - text: "From above and below, close-up and wide, the kettle."
    category: conflicts
    expect: {subject: kettle, conflicts: [phi, shot]}
  - text: "Put the clock dead centre and on the right third."
    category: conflicts
    expect: {subject: clock, conflicts: [place]}
  - text: "Frame the mug tightly in a wide shot."
    category: conflicts
    expect: {subject: mug, conflicts: [shot]}
  - text: "A high-angle shot looking up at the tree."
    category: conflicts
    expect: {subject: tree, conflicts: [phi]}
  - text: "A bird's-eye view from the floor of the toy train."
    category: conflicts
    expect: {subject: toy train, conflicts: [phi]}
  - text: "Take the bike from the left and from the right."
    category: conflicts
    expect: {subject: bike, conflicts: [theta]}
  - text: "Shoot the cat from its left side and its right side at once."
    category: conflicts
    expect: {subject: cat, conflicts: [theta]}
  - text: "Keep the balloon in the top third and in the bottom third."
    category: conflicts
    expect: {subject: balloon, conflicts: [place]}
  - text: "Put the frog in the lower-left quadrant, no, the upper-right quadrant, both."
    category: conflicts
    expect: {subject: frog, conflicts: [place]}
  - text: "Full-length and head-and-shoulders at once, the butler."
    category: conflicts
    expect: {subject: butler, conflicts: [shot]}
  - text: "From behind the dog, but so we see its face head-on from the front."
    category: conflicts
    expect: {subject: dog, conflicts: [theta]}

  # ---------------------------------------------------------------- relations
  - text: "Photograph the cup in front of the can."
    category: relations
    expect: {relation: {kind: in_front_of, objects: [cup, can]}}
  - text: "Take a picture of the candle standing in front of the mirror."
    category: relations
    expect: {relation: {kind: in_front_of, objects: [candle, mirror]}}
  - text: "Get the kids in front of the fountain."
    category: relations
    expect: {relation: {kind: in_front_of, objects: [kids, fountain]}}
  - text: "Shoot the bottle with the glass placed in front of it."
    category: relations
    expect: {relation: {kind: in_front_of, objects: [glass, bottle]}}
  - text: "A photo of my son in front of the Christmas tree."
    category: relations
    expect: {relation: {kind: in_front_of, objects: [son, Christmas tree]}}
  - text: "Photograph the teapot behind the sugar bowl."
    category: relations
    expect: {relation: {kind: behind, objects: [teapot, sugar bowl]}}
  - text: "Shoot the cat hiding behind the curtain."
    category: relations
    expect: {relation: {kind: behind, objects: [cat, curtain]}}
  - text: "Get the jar standing behind the bread bin."
    category: relations
    expect: {relation: {kind: behind, objects: [jar, bread bin]}}
  - text: "Take the lamp with the plant behind it."
    category: relations
    expect: {relation: {kind: behind, objects: [plant, lamp]}}
  - text: "The fire engine should be behind the police car in the shot."
    category: relations
    expect: {relation: {kind: behind, objects: [fire engine, police car]}}
  - text: "Photograph the mug and the teapot side by side."
    category: relations
    expect: {relation: {kind: side_by_side, objects: [mug, teapot]}}
  - text: "Get the cat and the dog sitting next to each other."
    category: relations
    expect: {relation: {kind: side_by_side, objects: [cat, dog]}}
  - text: "Shoot the apple and the pear side by side."
    category: relations
    expect: {relation: {kind: side_by_side, objects: [apple, pear]}}
  - text: "Line up the bear and the rabbit shoulder to shoulder and photograph them."
    category: relations
    expect: {relation: {kind: side_by_side, objects: [bear, rabbit]}}
  - text: "A photo of grandma and grandpa next to each other on the bench."
    category: relations
    expect: {relation: {kind: side_by_side, objects: [grandma, grandpa]}}
  - text: "Over the man's shoulder, the laptop."
    category: relations
    expect: {subject: laptop, relation: {kind: over_shoulder, objects: [laptop, man]}}
  - text: "Shoot over the girl's shoulder so we see the painting she's looking at."
    category: relations
    expect: {subject: painting, relation: {kind: over_shoulder, objects: [painting, girl]}}
  - text: "An over-the-shoulder shot from behind the chess player, looking at the board."
    category: relations
    expect: {subject: board, relation: {kind: over_shoulder, objects: [board, chess player]}}
  - text: "Take the cake over the baker's shoulder."
    category: relations
    expect: {subject: cake, relation: {kind: over_shoulder, objects: [cake, baker]}}
  - text: "Could you shoot the television over the boy's shoulder?"
    category: relations
    expect: {subject: television, relation: {kind: over_shoulder, objects: [television, boy]}}
  - text: "The dog with the house in the background."
    category: relations
    expect: {subject: dog, relation: {kind: in_background, objects: [dog, house]}}
  - text: "Get my daughter with the Eiffel Tower in the background."
    category: relations
    expect: {subject: daughter, relation: {kind: in_background, objects: [daughter, Eiffel Tower]}}
  - text: "Photograph the bicycle, with the mountains in the background."
    category: relations
    expect: {subject: bicycle, relation: {kind: in_background, objects: [bicycle, mountains]}}
  - text: "The vase in the foreground and the window in the background."
    category: relations
    expect: {subject: vase, relation: {kind: in_background, objects: [vase, window]}}
  - text: "A shot of the scarecrow with the barn far off in the background."
    category: relations
    expect: {subject: scarecrow, relation: {kind: in_background, objects: [scarecrow, barn]}}
  - text: "The salt on the left, the pepper on the right."
    category: relations
    expect: {relation: {kind: left_right, objects: [salt, pepper]}}
  - text: "Put the cat on the left and the dog on the right."
    category: relations
    expect: {relation: {kind: left_right, objects: [cat, dog]}}
  - text: "Photograph the fork on the left and the knife on the right."
    category: relations
    expect: {relation: {kind: left_right, objects: [fork, knife]}}
  - text: "Have the red car on the right and the blue van on the left."
    category: relations
    expect: {relation: {kind: left_right, objects: [van, car]}}
  - text: "Mum on the left, Dad on the right, please."
    category: relations
    expect: {relation: {kind: left_right, objects: [mum, dad]}}

  # ---------------------------------------------------------------- modifiers
  - text: "Shoot the low coffee table from directly overhead."
    category: modifiers
    expect: {subject: coffee table, phi: top-down}
  - text: "Photograph the high chair."
    category: modifiers
    expect: {subject: high chair, phi: null}
  - text: "Take a picture of the low table."
    category: modifiers
    expect: {subject: table, phi: null}
  - text: "Get a shot of the high shelf in the kitchen."
    category: modifiers
    expect: {subject: shelf, phi: null}
  - text: "Photograph the back door."
    category: modifiers
    expect: {subject: back door, theta: null}
  - text: "Could you take the front wheel of the bike?"
    category: modifiers
    expect: {subject: wheel, theta: null}
  - text: "A photo of the wide vase on the windowsill."
    category: modifiers
    expect: {subject: vase, shot: null}
  - text: "Take a picture of my close friend."
    category: modifiers
    expect: {subject: friend, shot: null}
  - text: "Photograph the top drawer."
    category: modifiers
    expect: {subject: drawer, place: null, phi: null}
  - text: "Take the left shoe."
    category: modifiers
    expect: {subject: shoe, theta: null, place: null}
  - text: "Photograph a nice cup."
    category: modifiers
    expect: {subject: cup, shot: null, phi: null}
  - text: "Photograph the side table."
    category: modifiers
    expect: {subject: side table, theta: null}
  - text: "Take a photo of the middle child."
    category: modifiers
    expect: {subject: child, place: null}
  - text: "Photograph the level crossing."
    category: modifiers
    expect: {subject: level crossing, phi: null}
  - text: "Snap the overhead lamp in the garage."
    category: modifiers
    expect: {subject: lamp, phi: null}
  - text: "Photograph the full moon."
    category: modifiers
    expect: {subject: moon, shot: null}
  - text: "Take a picture of the medium pizza."
    category: modifiers
    expect: {subject: pizza, shot: null}
  - text: "Get the top hat on the hook."
    category: modifiers
    expect: {subject: top hat, place: null, phi: null}
  - text: "Shoot the bottom step of the staircase."
    category: modifiers
    expect: {subject: step, place: null}
  - text: "A picture of the rear-view mirror, please."
    category: modifiers
    expect: {subject: rear-view mirror, theta: null}
  - text: "Photograph the right glove."
    category: modifiers
    expect: {subject: glove, theta: null, place: null}
  - text: "Take the high heels from the front."
    category: modifiers
    expect: {subject: high heels, phi: null, theta: front}
  - text: "Close-up of the low-fat yoghurt pot."
    category: modifiers
    expect: {subject: yoghurt pot, phi: null, shot: close-up}
  - text: "Photograph the wide-angle lens on the desk."
    category: modifiers
    expect: {subject: lens, shot: null}
  - text: "Shoot the centre console of the car from above."
    category: modifiers
    expect: {subject: centre console, place: null, phi: top-down}
  - text: "Take a wide shot of the corner shop."
    category: modifiers
    expect: {subject: corner shop, shot: wide, place: null}
  - text: "Take a picture of the backpack."
    category: modifiers
    expect: {subject: backpack, theta: null}
  - text: "Take a picture of the half-full glass from the side."
    category: modifiers
    expect: {subject: glass, shot: null, theta: profile}
  - text: "The overhead projector, please, at eye level."
    category: modifiers
    expect: {subject: overhead projector, phi: eye-level}
  - text: "Shoot the framed profile portrait on the wall."
    category: modifiers
    expect: {subject: portrait, theta: null}
  - text: "Take the bird feeder hanging from the high branch."
    category: modifiers
    expect: {subject: bird feeder, phi: null}
  - text: "Photograph the left-handed scissors."
    category: modifiers
    expect: {subject: scissors, theta: null, place: null}
  - text: "Photograph the front door from the left."
    category: modifiers
    expect: {subject: front door, theta: viewer-left}
  - text: "Get the centrepiece on the dining table."
    category: modifiers
    expect: {subject: centrepiece, place: null}
  - text: "Take a photo of the frontman of the band."
    category: modifiers
    expect: {subject: frontman, theta: null}

  # ---------------------------------------------------------------- non_ascii
  - text: "Photograph the café from across the street; wide, please."
    category: non_ascii
    expect: {subject: café, shot: wide}
  - text: "Close‑up of the crème brûlée, please."
    category: non_ascii
    expect: {subject: crème brûlée, shot: close-up}
  - text: "Take Zoë’s piñata from below."
    category: non_ascii
    expect: {subject: piñata, phi: low}
  - text: "Photograph “the vase” from the front."
    category: non_ascii
    expect: {subject: vase, theta: front}
  - text: "Shoot the teapot from 30° above."
    category: non_ascii
    expect: {subject: teapot, phi: 30}
  - text: "Put the croissant 🥐 in the centre."
    category: non_ascii
    expect: {subject: croissant, place: center}
  - text: "A bird’s‑eye view of the paella."
    category: non_ascii
    expect: {subject: paella, phi: top-down}
  - text: "Shoot the dog 🐶 from a low angle."
    category: non_ascii
    expect: {subject: dog, phi: low}
  - text: "Get a wide shot of the château."
    category: non_ascii
    expect: {subject: château, shot: wide}
  - text: "The jalapeño — extreme close‑up."
    category: non_ascii
    expect: {subject: jalapeño, shot: extreme close-up}
  - text: "Photograph the 猫 (the cat) from behind."
    category: non_ascii
    expect: {subject: cat, theta: behind}
  - text: "Take the matryoshka doll (матрёшка) from the front."
    category: non_ascii
    expect: {subject: matryoshka doll, theta: front}
  - text: "Overhead – centred – the crêpe."
    category: non_ascii
    expect: {subject: crêpe, phi: top-down, place: center}
  - text: "Move 45° to the left and shoot the façade."
    category: non_ascii
    expect: {subject: façade, theta: viewer-left, theta_deg: 45}
  - text: "Put the jam jar in the upper‑right quadrant ✨"
    category: non_ascii
    expect: {subject: jam jar, place: upper-right quadrant}
  - text: "Take the naïve painting at eye level."
    category: non_ascii
    expect: {subject: painting, phi: eye-level}
  - text: "Full‑length shot of the señora in the doorway."
    category: non_ascii
    expect: {subject: señora, shot: full}
  - text: "Shoot the smørrebrød from directly above 😋"
    category: non_ascii
    expect: {subject: smørrebrød, phi: top-down}
  - text: "Medium shot of the barista at Café Müller."
    category: non_ascii
    expect: {subject: barista, shot: medium}
  - text: "Put the bonsai (盆栽) on the left third."
    category: non_ascii
    expect: {subject: bonsai, place: left third}
  - text: "Don’t shoot the piñata from behind."
    category: non_ascii
    expect: {subject: piñata, not: {theta: behind}}
  - text: "Take the crème caramel from 50 cm away."
    category: non_ascii
    expect: {subject: crème caramel, distance_m: 0.5}
  - text: "Shoot the soup bowl from 2 m away."
    category: non_ascii
    expect: {subject: soup bowl, distance_m: 2.0}

  # ---------------------------------------------------------------- moods
  - text: "A dramatic shot of the castle."
    category: moods
    expect: {subject: castle, phi: low}
  - text: "Make the wrestler look dramatic."
    category: moods
    expect: {subject: wrestler, phi: low}
  - text: "Something dramatic for the motorbike, please."
    category: moods
    expect: {subject: motorbike, phi: low}
  - text: "A really dramatic photo of the old oak tree."
    category: moods
    expect: {subject: oak tree, phi: low}
  - text: "Give me a dramatic picture of the tin robot."
    category: moods
    expect: {subject: robot, phi: low}
  - text: "An intimate portrait of my grandmother."
    category: moods
    expect: {subject: grandmother, shot: close-up}
  - text: "Something intimate of the couple holding hands."
    category: moods
    expect: {subject: couple, shot: close-up}
  - text: "Take an intimate picture of the sleeping baby."
    category: moods
    expect: {subject: baby, shot: close-up}
  - text: "A calm, peaceful picture of the lake."
    category: moods
    expect: {subject: lake, shot: wide}
  - text: "I'd like a calm photo of the cat."
    category: moods
    expect: {subject: cat, shot: wide}
  - text: "Make the meadow feel peaceful."
    category: moods
    expect: {subject: meadow, shot: wide}
  - text: "A peaceful shot of the rowing boat on the water."
    category: moods
    expect: {subject: rowing boat, shot: wide}
  - text: "A dramatic, intimate shot of the violinist."
    category: moods
    expect: {subject: violinist, phi: low, shot: close-up}
  - text: "A cheerful photo of my dog."
    category: moods
    expect: {subject: dog}
  - text: "Make the two dolls look tense."
    category: moods
    expect: {subject: dolls}
  - text: "A moody picture of the teacup."
    category: moods
    expect: {subject: teacup}
  - text: "Something nostalgic of grandpa's old radio."
    category: moods
    expect: {subject: radio}
  - text: "A playful shot of the kittens."
    category: moods
    expect: {subject: kittens}
  - text: "A romantic picture of the roses."
    category: moods
    expect: {subject: roses}
  - text: "Make the garden gnome look a bit sinister."
    category: moods
    expect: {subject: garden gnome}
  - text: "A cosy, warm picture of the fireplace."
    category: moods
    expect: {subject: fireplace}
  - text: "Make the vase look elegant."
    category: moods
    expect: {subject: vase}
  - text: "A lonely-feeling shot of the park bench."
    category: moods
    expect: {subject: park bench}

  # ---------------------------------------------------------------- no_meaning
  - text: "Make it pop."
    category: no_meaning
    expect: {no_meaning: true}
  - text: "Do your thing."
    category: no_meaning
    expect: {no_meaning: true}
  - text: "Something cool."
    category: no_meaning
    expect: {no_meaning: true}
  - text: "Make it look amazing."
    category: no_meaning
    expect: {no_meaning: true}
  - text: "Surprise me!"
    category: no_meaning
    expect: {no_meaning: true}
  - text: "Just make it good, you know?"
    category: no_meaning
    expect: {no_meaning: true}
  - text: "Give it some vibes."
    category: no_meaning
    expect: {no_meaning: true}
  - text: "Make the sofa pop."
    category: no_meaning
    expect: {no_meaning: true}
  - text: "Something cool with the skateboard."
    category: no_meaning
    expect: {no_meaning: true}
  - text: "Give the cake a bit of magic."
    category: no_meaning
    expect: {no_meaning: true}
  - text: "Do whatever you think is best with the flowers."
    category: no_meaning
    expect: {no_meaning: true}
  - text: "Wow me with the lamp."
    category: no_meaning
    expect: {no_meaning: true}
  - text: "Make it more Instagram."
    category: no_meaning
    expect: {no_meaning: true}
  - text: "Let's make art."
    category: no_meaning
    expect: {no_meaning: true}
  - text: "You know what I mean, just like last time."
    category: no_meaning
    expect: {no_meaning: true}
  - text: "Jazz it up a bit."
    category: no_meaning
    expect: {no_meaning: true}
