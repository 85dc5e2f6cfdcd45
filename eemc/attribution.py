"""Where the training data comes from: the notice every derived file carries (thesis §5.1)."""
from __future__ import annotations

BANDAI_NAMCO: dict[str, str] = {
    "name": "Bandai-Namco-Research-Motiondataset (locomotion subset)",
    "url": "https://github.com/BandaiNamcoResearchInc/Bandai-Namco-Research-Motiondataset",
    "licence": "CC BY-NC 4.0",
    "attribution": "Bandai Namco Research Inc.",
    "citation": ("Kobayashi et al., \"Motion Capture Dataset for Practical Use of AI-based "
                 "Motion Editing and Stylization\", arXiv:2306.08861, 2023."),
}
"""The Bandai-Namco dataset's identity and licence; derived data adds its own ``note``."""
