"""What ran on the paper's MicroBlaze: the decoder driver, critic, actor, templates, modules."""
