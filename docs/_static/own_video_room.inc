.. list-table::
   :header-rows: 1

   * - method
     - Abs Rel
     - Sq Rel
     - RMSE
     - δ<1.25
     - normal median°
   * - constant (median-scaled)
     - 0.196
     - 0.213
     - 0.708
     - 0.710
     - 13.7
   * - model
     - 0.196
     - 0.213
     - 0.708
     - 0.710
     - 13.8
