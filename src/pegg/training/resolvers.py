"""OmegaConf resolvers used by the configs (registered once, on import)."""

from omegaconf import OmegaConf

from pegg.data.normalise import channels_for


def register_resolvers() -> None:
    """``${pegg.channels:rgbd}`` -> 4: input channels follow from the modality, set once."""
    if not OmegaConf.has_resolver("pegg.channels"):
        OmegaConf.register_new_resolver("pegg.channels", channels_for)


register_resolvers()
