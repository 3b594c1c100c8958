"""PyTorch networks of the sequence baselines (Table 3). Imported only through ``deps.torch()`` callers.

Both map a (batch, steps, 9) normalised sequence to one logit of P(non-yielding).
"""

from __future__ import annotations

import torch
from torch import nn


class BiLstmNet(nn.Module):
    """Bidirectional LSTM (paper: 2 layers x 128 units per direction, dropout 0.3) and a linear read-out of
    the top layer's last forward and backward hidden states."""

    def __init__(self, n_features: int, hidden: int, layers: int, dropout: float) -> None:
        super().__init__()
        self.lstm = nn.LSTM(n_features, hidden, num_layers=layers, batch_first=True, bidirectional=True,
                            dropout=dropout if layers > 1 else 0.0)
        self.drop = nn.Dropout(dropout)
        self.out = nn.Linear(2 * hidden, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        _, (h, _) = self.lstm(x)
        top = torch.cat([h[-2], h[-1]], dim=1)  # h: (layers * 2, batch, hidden), last two = top layer
        return self.out(self.drop(top)).squeeze(-1)


class CapformerNet(nn.Module):
    """CAPformer-style transformer encoder (paper: 4 layers, 8 heads, d = 256, feed-forward 1024, MLP head
    of 128): a linear embedding of each step plus a learned position embedding, pre-norm encoder layers,
    mean pooling over the steps, then Linear(d, 128) - ReLU - Dropout - Linear(128, 1)."""

    def __init__(self, n_features: int, steps: int, d_model: int, heads: int, layers: int, ff: int,
                 head_hidden: int, dropout: float) -> None:
        super().__init__()
        self.embed = nn.Linear(n_features, d_model)
        self.position = nn.Parameter(torch.randn(1, steps, d_model) * 0.02)
        layer = nn.TransformerEncoderLayer(d_model, heads, ff, dropout, batch_first=True, norm_first=True)
        self.encoder = nn.TransformerEncoder(layer, layers, enable_nested_tensor=False)
        self.norm = nn.LayerNorm(d_model)
        self.head = nn.Sequential(nn.Linear(d_model, head_hidden), nn.ReLU(), nn.Dropout(dropout),
                                  nn.Linear(head_hidden, 1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        z = self.encoder(self.embed(x) + self.position[:, : x.shape[1]])
        return self.head(self.norm(z.mean(dim=1))).squeeze(-1)
