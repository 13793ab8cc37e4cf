"""Image to model by explanation: decompose, propose, render and compare, keep the simplest."""
