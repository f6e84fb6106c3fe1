"""``specsource demo``: the manual's walkthrough on the bundled example."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, cast

import typer

from specsource.examples import examples_dir

if TYPE_CHECKING:
    from specsource.job import ConvertResult

__all__ = ["demo_command", "examples_dir"]


def demo_command(
    output_dir: Annotated[
        Path, typer.Option("--output-dir", help="Where to write the demo's ray files.")
    ] = Path("specsource-demo"),
    full: Annotated[
        bool,
        typer.Option(
            "--full/--quick",
            help="Also write the manual's 150-rays-per-pixel file (90 MB) and a 31-band spectral one.",
        ),
    ] = True,
) -> None:
    """Run the manual's walkthrough: the Source Wizard values on the bundled 150 × 100 image."""
    from specsource.cli.convert import run_convert

    examples = examples_dir()
    image = examples / "colorchecker.png"
    config = examples / "manual_example.toml"
    output_dir.mkdir(parents=True, exist_ok=True)
    print(f"image   {image} (150 x 100 pixels: the ColorChecker from measured reflectances)")
    print(
        f"wizard  {config}: scene 3000 x 2000 mm at (0,0,-10000), circular target r = 50 mm at (0,0,8)"
    )
    print("step 1  one ray per pixel, TracePro text (the manual: at most 45,000 rays)")
    first = run_convert(image, output_dir / "TestBitmapOneRayPerPixel.txt", {}, config_path=config)
    if full:
        print(
            "step 2  150 rays per pixel, Zemax OpticStudio binary (the manual: about 2.7 million rays)"
        )
        run_convert(
            image,
            output_dir / "TestBitmap150RaysPerPixel.sdf",
            {"rays-per-pixel": 150},
            config_path=config,
        )
        from specsource.config import load_toml

        rgb3_only = ("mode", "wavelengths-nm", "weights")
        wizard = {k: v for k, v in load_toml(config).items() if k not in rgb3_only}
        print(
            "step 3  beyond the manual: the scene's spectrum in 31 bands, colour exact (IES TM-25)"
        )
        run_convert(
            image,
            output_dir / "TestBitmapSpectral31Bands.tm25ray",
            # A floor of one ray per band keeps the darkest patches colour-exact too.
            wizard | {"bands": 31, "rays-per-pixel": 150, "min-rays-per-pixel": 31},
        )
    first_path = cast("ConvertResult", first).path
    print(
        f"done: insert the files as a file source at (0,0,0); `specsource inspect {first_path}` describes one"
    )
