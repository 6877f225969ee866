"""The perception model's card (data/models/perception/README.md): model.json's record
of a training as a page a person reads; photoagent/training.py writes it beside the
weights."""

from __future__ import annotations


def model_card(card: dict) -> str:
    """The card as a page a person reads."""
    seg, cls, data = card["segmenter"], card["classifier"], card["data"]
    return "\n".join([
        "# Perception model of the embedded world", "",
        "Two small networks, made by `make train-perception` (photoagent/training.py): a "
        "segmenter (photoagent/perception/learned.py) that labels each pixel with the kind "
        "of object it shows, whose labels photoagent/perception/fuse.py fuses over the views "
        "into objects in 3D, and a crop classifier (photoagent/perception/crop_classifier.py) "
        "that names each object, and gives the kinds with a front their facing, from its "
        "full-resolution crops and its size.", "",
        f"- Classes ({len(card['classes'])}): {', '.join(card['classes'])}.",
        f"- Kinds with a facing: {', '.join(card['facing_classes'])}.",
        f"- Kinds that things rest on or in: {', '.join(card['holders'])}.",
        f"- Data: {data['layouts']} random layouts of the object library "
        f"(photoagent/sim/synthetic.py), {data['views_per_layout']} views each rendered at "
        f"{data['image_size'][0]}x{data['image_size'][1]}: {data['train_views']} training "
        f"views (the segmenter sees {card['net_size'][0]}x{card['net_size'][1]}), "
        f"{data['train_crops']} training crops ({card['crop']}x{card['crop']}, "
        f"{data['train_patches']} of them patches of the support, no object); "
        f"{data['held_out_layouts']} layouts held out; each small thing rests, with "
        f"chance {data['naming_rest_share']}, on a thing that holds things where the layout "
        f"has one; scene files used: "
        f"{data['scene_files_used']}.",
        f"- Seed {card['seed']}; segmenter {seg['epochs']} epochs, {seg['parameters']} "
        f"parameters; classifier {cls['epochs']} epochs, its facing trunk "
        f"{cls['facing_epochs']} epochs of the {cls['facing_crops']} crops of kinds with a "
        f"front (with those of {data['facing_layouts']} facing layouts: the kinds with a "
        "front, half the small things resting on what holds things), "
        f"{cls['parameters']} parameters.",
        f"- Time on the 2-core CPU: {card['seconds']['total']:.0f} s "
        f"(rendering {card['seconds']['generate']:.0f} s, segmenter "
        f"{card['seconds']['segmenter']:.0f} s, classifier {card['seconds']['classifier']:.0f} "
        f"s, facing {card['seconds']['facing']:.0f} s).",
        f"- Held-out layouts, segmenter, per object seen in a view "
        f"({seg['held_out']['objects']}): majority label right "
        f"{100 * seg['held_out']['label_accuracy']:.1f}%, mostly taken for background "
        f"{100 * seg['held_out']['missed']:.1f}%.",
        f"- Held-out layouts, classifier, per object crop ({cls['held_out']['crops']}): "
        f"label accuracy {100 * cls['held_out']['label_accuracy']:.1f}%, called no object "
        f"{100 * cls['held_out']['objects_called_none']:.1f}%; facing error median "
        f"{cls['held_out']['facing_median_deg']} deg, 90th percentile "
        f"{cls['held_out']['facing_p90_deg']} deg; support patches "
        f"({cls['held_out']['patches']}) called no object "
        f"{100 * cls['held_out']['patches_called_none']:.1f}%.",
        f"- Calibration on the same held-out crops ({cls['calibration']['crops']}, patches "
        f"included): softmax temperature {cls['calibration']['temperature']}, expected "
        f"calibration error {cls['calibration']['ece_at_1']} at temperature 1, "
        f"{cls['calibration']['ece']} at it.",
        "- On the scene files (never trained on): tests/benchmarks/bench_perception.py.", ""])
